"""Impact-hammer records to FRFs: hit detection, windows, hit rejection and averaging.

The paper's modal test (section 3.2) strikes the stage with a force-transducer hammer and records
four triaxial accelerometers. Each record may hold several hits; several records may be pooled.

Every rising crossing of the trigger level (on the force minus its record median) starts a *hit*.
The processing adapts to the record, as a triggered acquisition delivers it:

* **block**: by default from the pre-trigger to the next hit's pre-trigger or the end of the
  record; all hits then share the shortest such length (one frequency grid), and a hit whose room
  is less than half the longest is rejected rather than coarsening every other one. With
  ``block_length_s`` the block has that length and a hit whose block does not fit is rejected;
* **pre-trigger**: what the record has before the crossing, up to ``pre_trigger_s``; a hit at the
  very first samples is processed with no pre-trigger;
* **force offset**: the mean of the samples *before the pulse's onset* (the onset is where the
  force first leaves the noise band, ``ONSET_NOISE_FACTOR`` robust standard deviations of the
  record, walking back from the crossing, with ``ONSET_GUARD_SAMPLES`` more kept out); zero when the
  record has no such sample. A mean that took in the rising edge would be subtracted over the whole
  force window and remove part of the impulse. Each hit's report says which offset was used;
* **force window**: the force is kept for ``pre-trigger + force_window_s`` and zeroed afterwards,
  removing the sensor noise of the silent rest of the block; a record whose force is already exactly
  zero over the rest of the block was windowed by the acquisition and is not windowed again;
* **exponential window** ``w(t) = exp(-t / tau)`` on force *and* responses. Applied to both, it
  turns the block into the response of the same structure with every pole moved by ``-1/tau``
  (``y(t) w(t) = (h w) * (f w)`` exactly), so damping estimated from windowed data is corrected
  exactly by shifting the poles back (:func:`ddfs.science.identification.lscf.remove_exponential_window`);
  to first order the added damping ratio is ``zeta_added = 1 / (omega_n tau)``.

A hit is rejected, with the reason kept in its :class:`HitReport`, when

* a second impact follows it (double hit: hammer bounce): after the main pulse has fallen below
  ``double_hit_fraction`` of the hit's peak, the force exceeds that level again inside its block
  (a crossing within ``force_window_s`` of the trigger is that hit's bounce, never a new hit);
* any channel is overloaded inside the block: it reaches the given full-scale level, or (without
  one) holds its extreme value on ``clip_samples`` or more samples, the flat top of a clipped signal;
* its block does not fit (fixed ``block_length_s``) or is too short (adaptive block).

The FRF is averaged over all accepted hits of all records (one FFT per channel per hit) with the
estimator of :func:`ddfs.science.identification.frf_estimate.frf_from_spectra`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.fft

from ddfs.science.errors import InvalidInput
from ddfs.science.identification.frf_estimate import Estimator, FrfEstimate, frf_from_spectra
from ddfs.science.identification.spectra import SegmentSpectra
from ddfs.science.measurement import Measurement


class HammerError(InvalidInput):
    """Invalid arguments or records for impact-test processing."""


# The pulse onset: where the force, walking back from the trigger crossing, falls inside this many
# robust standard deviations (1.4826 MAD) of the record's force; at least ONSET_FLOOR of the peak,
# so a noise-free record stops at its exact zeros and not inside rounding noise.
ONSET_NOISE_FACTOR = 5.0
ONSET_FLOOR = 1e-6
# Samples just before the onset left out of the offset mean as well (the first rise of a pulse
# sits below any noise band).
ONSET_GUARD_SAMPLES = 2
# Adaptive block: a hit with less room than this fraction of the longest hit's is rejected.
MIN_BLOCK_FRACTION = 0.5


@dataclass(frozen=True)
class HitReport:
    """One detected impact and what was done with it.

    Attributes
    ----------
    record_index : int
        Index of the record in the input sequence.
    trigger_time_s : float
        Time of the trigger-level crossing from the record start, s.
    peak_force_n : float
        Peak of the baseline-corrected force of the main pulse, N.
    accepted : bool
    reason : str
        Empty when accepted, else why the hit was rejected.
    pre_trigger_s : float
        Pre-trigger used for this hit (what the record had, up to the setting), s.
    force_offset_n : float
        Offset subtracted from the force, N.
    offset_source : str
        How the offset was found (samples before the onset, or zero and why).
    force_windowed : bool
        The acquisition had already windowed the force (exact zeros after the pulse): no second window.
    """

    record_index: int
    trigger_time_s: float
    peak_force_n: float
    accepted: bool
    reason: str
    pre_trigger_s: float = 0.0
    force_offset_n: float = 0.0
    offset_source: str = ""
    force_windowed: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "record_index": self.record_index,
            "trigger_time_s": self.trigger_time_s,
            "peak_force_n": self.peak_force_n,
            "accepted": self.accepted,
            "reason": self.reason,
            "pre_trigger_s": self.pre_trigger_s,
            "force_offset_n": self.force_offset_n,
            "offset_source": self.offset_source,
            "force_windowed": self.force_windowed,
        }


@dataclass(frozen=True)
class HammerResult:
    """FRF from impact records and the bookkeeping needed to trust it.

    Attributes
    ----------
    frf : FrfEstimate
        Averaged over the accepted hits (``frf.n_averages`` of them).
    hits : tuple of HitReport
        Every detected hit, accepted or not, in record and time order.
    sample_rate_hz : float
    pre_trigger_s : float
        The pre-trigger setting (each hit's own is in its report).
    block_length_s : float
        Block length used by every accepted hit, s (the frequency resolution is its inverse).
    force_window_s : float
    exponential_tau_s : float or None
        Time constant of the exponential window (s); None when no window was applied.
    block_adaptive : bool
        True when the block followed the records (no ``block_length_s`` given).
    """

    frf: FrfEstimate
    hits: tuple[HitReport, ...]
    sample_rate_hz: float
    pre_trigger_s: float
    block_length_s: float
    force_window_s: float
    exponential_tau_s: float | None
    block_adaptive: bool = False

    @property
    def n_accepted(self) -> int:
        return sum(h.accepted for h in self.hits)

    def added_damping_ratio(self, frequency_hz: float | np.ndarray) -> float | np.ndarray:
        """First-order damping ratio added by the exponential window, ``1 / (omega_n tau)``."""
        if self.exponential_tau_s is None:
            return np.zeros_like(np.asarray(frequency_hz, dtype=float))
        return 1.0 / (2 * np.pi * np.asarray(frequency_hz, dtype=float) * self.exponential_tau_s)

    def to_dict(self) -> dict[str, Any]:
        return {
            "frf": self.frf.to_dict(),
            "hits": [h.to_dict() for h in self.hits],
            "n_accepted": self.n_accepted,
            "window": {
                "sample_rate_hz": self.sample_rate_hz,
                "pre_trigger_s": self.pre_trigger_s,
                "block_length_s": self.block_length_s,
                "block_adaptive": self.block_adaptive,
                "force_window_s": self.force_window_s,
                "exponential_tau_s": self.exponential_tau_s,
                "added_damping": "zeta_added = 1 / (omega_n * exponential_tau_s)",
            },
        }


def _pulses(above: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each run of True samples, stop exclusive."""
    edges = np.diff(above.astype(np.int8), prepend=0, append=0)
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _overload(values: np.ndarray, full_scale: float | None, clip_samples: int) -> int:
    """Samples at full scale in a block (0 when the channel is not overloaded)."""
    magnitude = np.abs(values)
    if full_scale is not None:
        count = int(np.count_nonzero(magnitude >= full_scale * (1 - 1e-9)))
        return count
    peak = magnitude.max()
    if peak == 0:
        return 0
    count = int(np.count_nonzero(magnitude >= peak * (1 - 1e-12)))
    return count if count >= clip_samples else 0


@dataclass
class _Hit:
    """A hit while it is being processed (block limits in samples of its record)."""

    record: int
    start: int
    peak: float
    first: int
    last: int
    reason: str = ""
    offset: float = 0.0
    offset_source: str = ""
    windowed: bool = False


def _onset(detrended: np.ndarray, start: int, peak: float, noise: float) -> int:
    """First sample of the pulse: walking back from the crossing while the force is outside the noise band."""
    band = max(ONSET_NOISE_FACTOR * noise, ONSET_FLOOR * peak)
    i = start
    while i > 0 and abs(detrended[i - 1]) > band:
        i -= 1
    return i


def _second_impact(force: np.ndarray, start: int, stop: int, last: int, peak: float, fraction: float, fs: float) -> str:
    """A reason when the force rises above ``fraction * peak`` again after the main pulse, else ''."""
    # The main pulse ends where it first falls below the double-hit level (not the trigger level,
    # which is set by the record's largest hit); any later excursion above that level is a second impact.
    limit = fraction * peak
    tail = np.abs(force[start:last])
    peak_at = int(np.argmax(tail[: stop - start]))
    below = np.flatnonzero(tail[peak_at:] < limit)
    pulse_end = peak_at + (int(below[0]) if below.size else tail.shape[0])
    second = np.flatnonzero(tail[pulse_end:] > limit)
    if second.size:
        return f"double hit: second impact {(pulse_end + second[0]) / fs * 1e3:.3g} ms after the trigger"
    return ""


def process_hammer_records(
    records: Sequence[Measurement],
    *,
    force_channel: str,
    response_channels: Sequence[str],
    block_length_s: float | None = None,
    pre_trigger_s: float = 0.005,
    force_window_s: float = 0.01,
    exponential_tau_s: float | None = None,
    trigger_fraction: float = 0.1,
    trigger_level_n: float | None = None,
    double_hit_fraction: float = 0.05,
    overload_levels: Mapping[str, float] | None = None,
    clip_samples: int = 3,
    estimator: Estimator = "H1",
) -> HammerResult:
    """FRFs from one or several impact records.

    Parameters
    ----------
    records : sequence of Measurement
        Uniformly sampled records, one sample rate for all, holding the force and response channels.
    force_channel : str
        Hammer force (N).
    response_channels : sequence of str
        Responses (accelerations in m/s^2 give accelerance).
    block_length_s : float, optional
        Length of each hit's block (s); sets the frequency resolution ``1 / block_length_s``.
        Default: from the pre-trigger to the next hit or the record end (module docstring).
    pre_trigger_s : float
        Longest block start before the trigger crossing (s); shorter when the record has less.
    force_window_s : float
        Force kept for this long after the trigger (s), zero afterwards.
    exponential_tau_s : float, optional
        Time constant of the exponential window on all channels (s); None for no window.
    trigger_fraction, trigger_level_n : float
        Trigger on ``trigger_level_n`` (N) if given, else on ``trigger_fraction`` of each record's
        largest force.
    double_hit_fraction : float
        A second impact larger than this fraction of the hit's peak rejects the hit.
    overload_levels : mapping, optional
        Channel -> full-scale level; channels without one are checked for flat tops.
    clip_samples : int
        Samples at the block's extreme value that mark a flat top (clipping).
    estimator : {'H1', 'H2', 'Hv'}

    Returns
    -------
    HammerResult
    """
    if not records:
        raise HammerError("no records given")
    if not response_channels:
        raise HammerError("need at least one response channel")
    if (block_length_s is not None and block_length_s <= 0) or pre_trigger_s < 0 or force_window_s <= 0:
        raise HammerError(
            f"block_length_s ({block_length_s}) and force_window_s ({force_window_s}) must be > 0, "
            f"pre_trigger_s ({pre_trigger_s}) >= 0"
        )
    if block_length_s is not None and pre_trigger_s + force_window_s > block_length_s:
        raise HammerError(f"pre_trigger_s + force_window_s ({pre_trigger_s + force_window_s} s) exceeds the block")
    if exponential_tau_s is not None and exponential_tau_s <= 0:
        raise HammerError(f"exponential_tau_s must be > 0 s, got {exponential_tau_s}")
    if not 0 < trigger_fraction < 1:
        raise HammerError(f"trigger_fraction must be in (0, 1), got {trigger_fraction}")
    if not 0 < double_hit_fraction < 1:
        raise HammerError(f"double_hit_fraction must be in (0, 1), got {double_hit_fraction}")
    if clip_samples < 2:
        raise HammerError(f"clip_samples must be >= 2, got {clip_samples}")
    rates = {r.sample_rate for r in records}
    if None in rates or len(rates) != 1:
        raise HammerError(f"all records need one sample rate, got {sorted(map(str, rates))}")
    fs = float(rates.pop())
    overload_levels = dict(overload_levels or {})
    channels = [force_channel, *response_channels]
    for name in overload_levels:
        if name not in channels:
            raise HammerError(f"overload level given for {name!r}, which is not a processed channel")

    adaptive = block_length_s is None
    n_block = None if adaptive else int(round(block_length_s * fs))
    n_pre = int(round(pre_trigger_s * fs))
    n_force_window = int(round(force_window_s * fs))
    # A crossing this soon after a hit's is that hit's bounce, not a new hit.
    n_separation = n_force_window if adaptive else n_block

    hits: list[_Hit] = []
    ignored: list[HitReport] = []
    data_of: list[np.ndarray] = []
    for k, record in enumerate(records):
        data = np.vstack([record[name] for name in channels])
        data_of.append(data)
        raw = data[0]
        detrended = raw - np.median(raw)
        level = trigger_level_n if trigger_level_n is not None else trigger_fraction * np.abs(detrended).max()
        if level <= 0:
            raise HammerError(f"record {k}: trigger level {level} N is not positive (no force?)")
        noise = 1.4826 * float(np.median(np.abs(detrended - np.median(detrended))))
        record_hits: list[tuple[int, int, float]] = []
        for start, stop in _pulses(np.abs(detrended) > level):
            peak = float(np.abs(detrended[start:stop]).max())
            if record_hits and start < record_hits[-1][0] + n_separation:
                owner = record_hits[-1][0]
                where = "force window" if adaptive else "block"
                ignored.append(HitReport(k, start / fs, peak, False, f"inside the {where} of the hit at {owner / fs:.6g} s (double hit)"))
                continue
            record_hits.append((start, stop, peak))
        n_t = raw.shape[0]
        for h, (start, stop, peak) in enumerate(record_hits):
            first = start - min(n_pre, start)
            if adaptive:
                if h + 1 < len(record_hits):
                    following = record_hits[h + 1][0]
                    last = max(following - min(n_pre, following - start), start + 1)
                else:
                    last = n_t
            else:
                last = first + n_block
            hit = _Hit(k, start, peak, first, last)
            if not adaptive and last > n_t:
                hit.reason = f"record ends before the block ({(n_t - first) / fs:.4g} s left, block {n_block / fs:.4g} s)"
            else:
                hit.reason = _second_impact(detrended, start, stop, last, peak, double_hit_fraction, fs)
            # Force already windowed by the acquisition: exact zeros from after the pulse to the block end.
            nonzero = np.flatnonzero(raw[start:last] != 0.0)
            tail_zeros = (last - start) - (int(nonzero[-1]) + 1 if nonzero.size else 0)
            hit.windowed = tail_zeros > (last - start) // 2
            onset = _onset(detrended, start, peak, noise)
            clean = onset - ONSET_GUARD_SAMPLES - first
            if hit.windowed:
                hit.offset, hit.offset_source = 0.0, "zero: the force was windowed by the acquisition (exact zeros after the pulse)"
            elif clean >= 1:
                hit.offset = float(raw[first : first + clean].mean())
                hit.offset_source = f"mean of the {clean} samples before the pulse onset"
            else:
                hit.offset_source = "zero: no samples before the pulse onset"
            hits.append(hit)

    candidates = [h for h in hits if not h.reason]
    if adaptive and candidates:
        longest = max(h.last - h.first for h in candidates)
        for h in candidates:
            if h.last - h.first < MIN_BLOCK_FRACTION * longest:
                h.reason = (f"only {(h.last - h.first) / fs:.4g} s to the next hit or the record end, less than half "
                            f"of the longest ({longest / fs:.4g} s); set block_length_s to keep it")
        n_block = min(h.last - h.first for h in candidates if not h.reason)
    for h in hits:
        if h.reason:
            continue
        h.last = h.first + n_block
        for name, values in zip(channels, data_of[h.record]):
            n_clip = _overload(values[h.first : h.last], overload_levels.get(name), clip_samples)
            if n_clip:
                h.reason = f"overload: {name} at full scale on {n_clip} samples"
                break

    accepted = [h for h in hits if not h.reason]
    reports = ignored + [HitReport(h.record, h.start / fs, h.peak, not h.reason, h.reason, (h.start - h.first) / fs,
                                   h.offset, h.offset_source, h.windowed) for h in hits]
    reports.sort(key=lambda r: (r.record_index, r.trigger_time_s))
    if not accepted:
        reasons = "; ".join(f"{r.trigger_time_s:.4g} s: {r.reason}" for r in reports) or "no hit crossed the trigger level"
        raise HammerError(f"no accepted hit ({reasons})")

    window = np.ones(n_block) if exponential_tau_s is None else np.exp(-np.arange(n_block) / (fs * exponential_tau_s))
    blocks = []
    for h in accepted:
        block = data_of[h.record][:, h.first : h.last].copy()
        force = block[0] - h.offset
        if not h.windowed:
            force[(h.start - h.first) + n_force_window :] = 0.0
        block[0] = force * window
        block[1:] *= window
        blocks.append(block)

    spectra = scipy.fft.rfft(np.stack(blocks, axis=1), axis=-1)  # (n_channels, n_hits, n_f)
    # Density scaling of a rectangular window, as scipy's csd would use (cancels in every FRF).
    segments = SegmentSpectra(scipy.fft.rfftfreq(n_block, 1.0 / fs), spectra, 1.0 / (fs * n_block), True, n_block)
    frf = frf_from_spectra(
        segments.select([0]),
        segments.select(slice(1, None)),
        estimator=estimator,
        input_names=[force_channel],
        output_names=list(response_channels),
    )
    return HammerResult(
        frf=frf,
        hits=tuple(reports),
        sample_rate_hz=fs,
        pre_trigger_s=n_pre / fs,
        block_length_s=n_block / fs,
        force_window_s=n_force_window / fs,
        exponential_tau_s=exponential_tau_s,
        block_adaptive=adaptive,
    )
