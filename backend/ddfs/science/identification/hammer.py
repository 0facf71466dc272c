"""Impact-hammer records to FRFs: hit detection, windows, hit rejection and averaging.

The paper's modal test (section 3.2) strikes the stage with a force-transducer hammer and records
four triaxial accelerometers. Each record may hold several hits; several records may be pooled.

Per record the force baseline (median) is removed and every rising crossing of the trigger level
starts a *hit*. A hit's block starts ``pre_trigger_s`` before the crossing and lasts
``block_length_s``. A hit is rejected, with the reason recorded, when

* its block does not fit in the record (pre-trigger before the start, or the record ends first);
* a second impact lies inside its block (double hit: hammer bounce, or the next hit too soon):
  after the main pulse has fallen below ``double_hit_fraction`` of the hit's peak, the force
  exceeds that level again;
* any channel is overloaded inside the block: it reaches the given full-scale level, or (without
  one) holds its extreme value on ``clip_samples`` or more samples, the flat top of a clipped signal;
* it starts inside the block of an earlier hit (then it is that hit's second impact).

Windows on each accepted block (``t`` from the block start):

* force window: the force is kept for ``pre_trigger_s + force_window_s`` and zeroed afterwards,
  removing the sensor noise of the silent rest of the block;
* exponential window ``w(t) = exp(-t / tau)`` on force *and* responses. Applied to both, it turns
  the block into the response of the same structure with every pole moved by ``-1/tau``
  (``y(t) w(t) = (h w) * (f w)`` exactly), so damping estimated from windowed data is corrected
  exactly by shifting the poles back (:func:`ddfs.science.identification.lscf.remove_exponential_window`);
  to first order the added damping ratio is ``zeta_added = 1 / (omega_n tau)``.

The FRF is averaged over all accepted hits of all records (one FFT per channel per hit) with the
estimator of :func:`ddfs.science.identification.frf_estimate.frf_from_spectra`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.fft

from ddfs.science.identification.frf_estimate import Estimator, FrfEstimate, frf_from_spectra
from ddfs.science.identification.spectra import SegmentSpectra
from ddfs.science.measurement import Measurement


class HammerError(ValueError):
    """Invalid arguments or records for impact-test processing."""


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
    """

    record_index: int
    trigger_time_s: float
    peak_force_n: float
    accepted: bool
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "record_index": self.record_index,
            "trigger_time_s": self.trigger_time_s,
            "peak_force_n": self.peak_force_n,
            "accepted": self.accepted,
            "reason": self.reason,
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
    sample_rate_hz, pre_trigger_s, block_length_s, force_window_s : float
    exponential_tau_s : float or None
        Time constant of the exponential window (s); None when no window was applied.
    """

    frf: FrfEstimate
    hits: tuple[HitReport, ...]
    sample_rate_hz: float
    pre_trigger_s: float
    block_length_s: float
    force_window_s: float
    exponential_tau_s: float | None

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


def process_hammer_records(
    records: Sequence[Measurement],
    *,
    force_channel: str,
    response_channels: Sequence[str],
    block_length_s: float,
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
    block_length_s : float
        Length of each hit's block (s); sets the frequency resolution ``1 / block_length_s``.
    pre_trigger_s : float
        Block start before the trigger crossing (s).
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
    if block_length_s <= 0 or pre_trigger_s < 0 or force_window_s <= 0:
        raise HammerError(
            f"block_length_s ({block_length_s}) and force_window_s ({force_window_s}) must be > 0, "
            f"pre_trigger_s ({pre_trigger_s}) >= 0"
        )
    if pre_trigger_s + force_window_s > block_length_s:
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

    n_block = int(round(block_length_s * fs))
    n_pre = int(round(pre_trigger_s * fs))
    n_force = n_pre + int(round(force_window_s * fs))
    window = np.ones(n_block) if exponential_tau_s is None else np.exp(-np.arange(n_block) / (fs * exponential_tau_s))
    force_window = window.copy()
    force_window[n_force:] = 0.0

    hits: list[HitReport] = []
    blocks: list[np.ndarray] = []
    for k, record in enumerate(records):
        data = np.vstack([record[name] for name in channels])
        force = data[0] - np.median(data[0])
        level = trigger_level_n if trigger_level_n is not None else trigger_fraction * np.abs(force).max()
        if level <= 0:
            raise HammerError(f"record {k}: trigger level {level} N is not positive (no force?)")
        pulses = _pulses(np.abs(force) > level)
        block_end = -1
        owner = -1
        for start, stop in pulses:
            peak = float(np.abs(force[start:stop]).max())
            trigger_time = start / fs
            if start < block_end:
                hits.append(HitReport(k, trigger_time, peak, False, f"inside the block of the hit at {owner / fs:.6g} s (double hit)"))
                continue
            first, last = start - n_pre, start - n_pre + n_block
            block_end, owner = last, start
            reason = ""
            if first < 0:
                reason = "pre-trigger starts before the record"
            elif last > force.shape[0]:
                reason = "record ends before the block"
            else:
                # The main pulse ends where it first falls below the double-hit level (not the
                # trigger level, which is set by the record's largest hit); any later excursion
                # above that level is a second impact.
                limit = double_hit_fraction * peak
                tail = np.abs(force[start:last])
                peak_at = int(np.argmax(tail[: stop - start]))
                below = np.flatnonzero(tail[peak_at:] < limit)
                pulse_end = peak_at + (int(below[0]) if below.size else tail.shape[0])
                second = np.flatnonzero(tail[pulse_end:] > limit)
                if second.size:
                    reason = f"double hit: second impact {(pulse_end + second[0]) / fs * 1e3:.3g} ms after the trigger"
                else:
                    for name, values in zip(channels, data):
                        n_clip = _overload(values[first:last], overload_levels.get(name), clip_samples)
                        if n_clip:
                            reason = f"overload: {name} at full scale on {n_clip} samples"
                            break
            hits.append(HitReport(k, trigger_time, peak, not reason, reason))
            if not reason:
                block = data[:, first:last].copy()
                pre = force[first:start]
                block[0] = (force[first:last] - (pre.mean() if pre.size else 0.0)) * force_window
                block[1:] *= window
                blocks.append(block)
    if not blocks:
        reasons = "; ".join(f"{h.trigger_time_s:.4g} s: {h.reason}" for h in hits) or "no hit crossed the trigger level"
        raise HammerError(f"no accepted hit ({reasons})")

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
    hits.sort(key=lambda h: (h.record_index, h.trigger_time_s))
    return HammerResult(
        frf=frf,
        hits=tuple(hits),
        sample_rate_hz=fs,
        pre_trigger_s=n_pre / fs,
        block_length_s=n_block / fs,
        force_window_s=(n_force - n_pre) / fs,
        exponential_tau_s=exponential_tau_s,
    )
