"""Peaks of the measured FRFs that the modal model does not explain: where to look again.

After the diagram's selection an expert compares the modal model's synthesis with the measured
FRFs and looks again where a clear, coherent resonance peak is not explained (on the real hits of
``tests/data/real/impact-hits`` the global diagram, grown to order 64, has no column at the
3108.8 Hz peak, 18.4 dB above its surroundings at coherence 0.97; growing the order to 96 finds it
but adds spurious columns elsewhere). A peak is searched again when all of these hold:

1. it is **clear**: a local maximum of the summed FRF ``P(f) = sum_o |H_o|^2``
   (:func:`~.mode_indicators.summed_frf_power`) whose prominence (``scipy.signal.peak_prominences``
   on ``10 log10 P``) reaches :data:`SEARCH_MIN_PROMINENCE_DB`: the expert's rule of the suite's
   real sets (``identification_cases.EXPERT_PEAK_PROMINENCE_DB``);
2. **no accepted mode stands for it**: none lies within ``merge_half_widths`` of its half-power
   half-widths (``max(zeta f, df)``) from the peak, the reach within which the confirmation calls
   two poles one resonance;
3. the **synthesis misses it**: the modal model (the band's LSFD of the modes) has no peak of its
   own there, i.e. no local maximum of ``sum_o |fit_o|^2`` within the same reach of the peak (the
   misfit ``sum_o |H_o - fit_o|^2`` below is two-sided: where the model stands above the data, an
   anti-resonance or a residual term's tail, or where its own peak lies beside the data's, it is
   the model's error, not a missing mode; on the real hits the band model stands 13.6 times above
   the data at 3108.8 Hz but has no peak there, and the mode is missing), and that misfit at the
   peak line is at least :data:`SEARCH_MIN_MISS` of the peak's own power and
   :data:`SEARCH_MIN_MISS_NOISE` times the noise there for one FRF: the H1 random error power
   (:func:`~.mode_confirmation.h1_random_error_power`) where the coherence states it, else the
   noise the data show around the peak (the median of :func:`difference_noise_power` on
   :func:`search_window`'s lines, the peak's half-power band left out; not the band fit's misfit,
   which beside a missing mode is the model's overshoot). Without the second, every ripple of a
   noise floor that stands 6 dB above its surroundings misses a quarter of its power and would be
   searched (a 4-mode case with a floor of 2-10 % of the FRFs' RMS and no coherence: 2 to 363
   peaks per extraction). Noise spread over several FRFs exceeds a multiple of its mean more
   rarely than one FRF's, so the gate is the level of the same tail probability for the FRFs the
   noise is spread over (:func:`miss_noise_gate`, :func:`noise_frfs`), in the units of the noise
   it is read against (a mean where the coherence states it, a median around the peak; the FRFs
   the noise is spread over counted with their noise's correlation on the peak's window,
   :func:`noise_correlation`, so that a noise all FRFs share through one force channel is one
   FRF's; :func:`line_noise`): in that case, seeds 0-5, the ripples reached 16.4 times the noise
   with one FRF and 7.8 with two, the gates against the median are 28.9 and 13.8 (13.8 at the
   mode below, its noise found spread over 2.0 FRFs), and a true 300 Hz mode (seed 2, floor 10 %,
   two FRFs) misses 19.8 times it;
4. it is **coherent**, where the coherence says something: its ``|H|^2``-weighted coherence at the
   peak line reaches :data:`SEARCH_MIN_COHERENCE`.

What is found there is then a mode only as any other is: a column stable over orders of a local
stabilisation diagram (:func:`~.lscf.zoom_orders` on :func:`search_window`) that passes the tests
of :mod:`.mode_confirmation` (:func:`~.peak_search.search_unexplained_peaks`).

The figures of the suite (the real hits, band 50-4000 Hz, the model of the 10 modes the diagram
accepts): the 3108 Hz peak misses 8.7 times its own power and 1.4e3 times the random error, at
coherence 0.970; 824 Hz (a decaying component of every hit) 0.74 and 815, coherence 0.995; the close
component beside 1518 Hz at 1521 Hz (2.9 of that mode's half-widths away; a damped exponential of
every hit's free decay, not a leakage side lobe) 0.56; the anti-resonance region
3121-3196 Hz, where the band fit stands 10-40 times above the data, has coherence 0.78-0.93 (0.951
at 3121 Hz, 3.6 dB); the peak at 3712 Hz beside the 3669/3690 Hz pair misses 0.06 of its power.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
import scipy.stats

from ddfs.science.identification.local_lsfd import line_spacing
from ddfs.science.identification.lscf import pole_frequency_damping

#: Least prominence of a peak of the summed FRF to be searched, dB (the expert's rule: a peak that
#: stands twice its surroundings in amplitude). It equals the suite's expert rule for the real hits'
#: truth (``identification_cases.EXPERT_PEAK_PROMINENCE_DB``): the gain measured on the real hits
#: (10 -> 11 modes) is therefore measured on the set it was chosen with, not on unseen data.
SEARCH_MIN_PROMINENCE_DB = 6.0
#: Least misfit of the modal model at the peak line, as a fraction of the peak's power: the
#: synthesis misses half the peak's amplitude or more (real hits: 0.56-8.7 at the peaks searched,
#: 0.06 and below where the accepted modes explain the peak).
SEARCH_MIN_MISS = 0.25
#: ... and, where the coherence states the noise, this many times the H1 random error power there
#: (real hits: 815-5e3 at the peaks searched), or the noise the data show around the peak: the gate
#: for one FRF. Where only noise is missed, one FRF's misfit at a line is exponential about the noise
#: power and exceeds 20 times it with probability exp(-20) = 2e-9; the misfit summed over several
#: FRFs is the sum of their exponentials, which exceeds 20 times its mean far more rarely (two FRFs
#: of equal noise: 1.7e-16), so over n FRFs the gate is the level of the same tail probability
#: (:func:`miss_noise_gate`: 11.6 for two FRFs of equal noise, 20 for one; against the median of
#: the noise around the peak, 13.8 and 28.9).
SEARCH_MIN_MISS_NOISE = 20.0
#: The tail probability of the gate: one FRF's noise alone (an exponential misfit) exceeds
#: SEARCH_MIN_MISS_NOISE times its mean this rarely.
SEARCH_MISS_NOISE_TAIL = float(np.exp(-SEARCH_MIN_MISS_NOISE))
#: Gamma(1)'s level of that tail (SEARCH_MIN_MISS_NOISE but for rounding), once, not per peak searched.
_ONE_FRF_LEVEL = float(scipy.stats.gamma.isf(SEARCH_MISS_NOISE_TAIL, 1.0))
#: Least coherence at the peak line where it is informative (real hits: 0.970-0.999 at the clear
#: peaks, 0.78-0.93 in the anti-resonance region the band fit does not reproduce). It equals the
#: suite's expert rule for the real hits' truth (``identification_cases.EXPERT_MIN_COHERENCE``), and
#: SEARCH_MIN_MISS and SEARCH_MIN_MISS_NOISE rest on figures of the same hits: the real-hit gain is
#: measured on the set these were chosen with.
SEARCH_MIN_COHERENCE = 0.95
#: Half-width of the local diagram's window, in lines at least (a lightly damped mode spans one or
#: two; the window also holds the background either side) ...
SEARCH_WINDOW_LINES = 20
#: ... and in the peak's half-power half-widths (as a mode's window, :mod:`.local_lsfd`).
SEARCH_WINDOW_HALF_WIDTHS = 5.0
#: Highest order of the local diagram (even orders from 2: up to this many poles in the window).
SEARCH_MAX_ORDER = 12


@dataclass(frozen=True)
class Peak:
    """A peak of the summed FRF that the modal model does not explain.

    Attributes
    ----------
    frequency_hz : float
        The peak line, Hz.
    prominence_db : float
        Its prominence on ``10 log10`` of the summed FRF, dB.
    half_width_hz : float
        Its half-power half-width read off the summed FRF (at least one line), Hz.
    miss : float
        The modal model's misfit at the peak line over the peak's power.
    miss_noise : float or None
        The same misfit over the noise power there (None when nothing states it).
    coherence : float or None
        ``|H|^2``-weighted coherence at the peak line (None where it says nothing).
    noise_source : str
        What ``miss_noise`` is measured against: ``the random error`` (H1, from the coherence) or
        ``the noise of the data around it`` (module docstring, test 3).
    """

    frequency_hz: float
    prominence_db: float
    half_width_hz: float
    miss: float
    miss_noise: float | None
    coherence: float | None
    noise_source: str = "the random error"

    def describe(self) -> str:
        parts = [f"{self.prominence_db:.1f} dB", f"the modal model misses {self.miss:.2g} of its power"]
        if self.miss_noise is not None:
            parts.append(f"{self.miss_noise:.3g} times {self.noise_source}")
        if self.coherence is not None:
            parts.append(f"coherence {self.coherence:.3f}")
        return f"the unexplained peak at {self.frequency_hz:.5g} Hz ({', '.join(parts)})"


def within_reach(poles: np.ndarray, frequency_hz: float, *, half_widths: float, df: float) -> np.ndarray:
    """Which of ``poles`` (rad/s, as measured) stand for a resonance at ``frequency_hz``: those no more
    than ``half_widths`` of their half-power half-widths (``max(zeta f, df)``, Hz) from it. Shape ``(n_poles,)``."""
    fn, zeta = pole_frequency_damping(np.asarray(poles, dtype=np.complex128).reshape(-1))
    return np.abs(fn - frequency_hz) <= half_widths * np.maximum(zeta * fn, df)


def _half_width(power: np.ndarray, k: int, df: float) -> float:
    """Half the width (Hz) over which the summed FRF stays above half the peak's power."""
    half = power[k] / 2
    left = k
    while left > 0 and power[left - 1] >= half:
        left -= 1
    right = k
    while right < power.shape[0] - 1 and power[right + 1] >= half:
        right += 1
    return max(0.5 * (right - left) * df, df)


def _window(frequency_hz: np.ndarray, fk: float, half_width_hz: float) -> tuple[float, float]:
    """:func:`search_window`'s ends for a peak at ``fk`` of half-power half-width ``half_width_hz``."""
    reach = max(SEARCH_WINDOW_HALF_WIDTHS * half_width_hz, SEARCH_WINDOW_LINES * line_spacing(frequency_hz))
    return max(fk - reach, float(frequency_hz[0])), min(fk + reach, float(frequency_hz[-1]))


def noise_frfs(noise_per_frf: np.ndarray, correlation: np.ndarray | None = None) -> float:
    """How many FRFs the noise of a line is spread over, ``nu``: the shape of the Gamma law with the
    mean and variance of the misfit ``sum_o |e_o|^2`` of noise alone (Satterthwaite's), shape
    ``(n_frf,)`` of the FRFs' noise powers ``s_o`` (the non-finite and zero ones left out).

    The noise ``e`` of the FRFs at a line is complex Gaussian of covariance ``C``; ``sum_o |e_o|^2``
    is a sum of exponentials of means the eigenvalues of ``C``, of mean ``tr C`` and variance
    ``tr C^2 = sum_op |C_op|^2``, so ``nu = (tr C)^2 / sum_op |C_op|^2 = (sum_o s_o)^2 /
    sum_op s_o s_p rho2_op`` with ``rho2_op`` the squared coherence of the noise of FRFs ``o`` and
    ``p`` (``correlation``, shape ``(n_frf, n_frf)``, :func:`noise_correlation`). Independent noise
    (``correlation`` None, the identity): ``(sum_o s_o)^2 / sum_o s_o^2``, ``n`` for ``n`` FRFs of
    equal noise; a noise all FRFs share (one force channel's): 1. Never below 1 nor above the
    independent FRFs' figure; 1 where none is known."""
    s = np.asarray(noise_per_frf, dtype=float)
    known = np.isfinite(s) & (s > 0)
    s = s[known]
    if not s.size:
        return 1.0
    independent = float(np.sum(s) ** 2 / np.sum(s**2))
    if correlation is None:
        return independent
    rho2 = np.asarray(correlation, dtype=float)[np.ix_(known, known)]
    shared = float(s @ rho2 @ s)
    return float(np.clip(np.sum(s) ** 2 / shared, 1.0, independent)) if shared > 0 else independent


#: Correlation of the second difference :func:`difference_residuals` of white noise at lags 0, 1, 2
#: lines (of its coefficients ``(-1/2, 1, -1/2)``: ``1``, ``-1/1.5``, ``0.25/1.5``; none beyond).
_DIFFERENCE_LAG_CORRELATION = np.array([1.0, -2.0 / 3.0, 1.0 / 6.0])


def _independent_lines(lines: np.ndarray, n_f: int) -> float:
    """How many independent lines the sample covariance of the residuals on ``lines`` (indices into
    the band's ``n_f``) is worth: ``N^2 / sum_kl rho(k - l)^2``, ``rho`` the residuals' correlation
    over lines (:data:`_DIFFERENCE_LAG_CORRELATION`; the band's end lines repeat their neighbours)."""
    at = np.clip(np.asarray(lines), 1, max(n_f - 2, 1))
    lag = np.abs(at[:, None] - at[None, :])
    rho = np.where(lag < _DIFFERENCE_LAG_CORRELATION.size, _DIFFERENCE_LAG_CORRELATION[np.minimum(lag, 2)], 0.0)
    return float(at.size**2 / np.sum(rho**2))


def noise_correlation(residuals: np.ndarray, lines: np.ndarray, n_f: int) -> np.ndarray | None:
    """The squared coherence of the FRFs' noise, estimated on a peak's window: ``|C_op|^2 / (C_oo
    C_pp)`` of the sample covariance ``C = r r^H / N`` of the complex residuals ``r`` (shape
    ``(n_frf, n_f)``, :func:`difference_residuals`) on ``lines``, shape ``(n_frf, n_frf)``, 1 on its
    diagonal; None with fewer than two FRFs or lines.

    For noise independent between FRFs, ``|C_op|^2 / (C_oo C_pp)`` of ``N`` lines has the mean
    ``1 / N_eff``, ``N_eff`` the lines' worth (:func:`_independent_lines`: about half of ``N``, the
    second differences of neighbouring lines being correlated): it is taken off, ``(x - 1/N_eff) /
    (1 - 1/N_eff)``, unbiased for any coherence to first order, so that independent FRFs keep
    their ``nu`` on average. Left unclipped per pair: :func:`noise_frfs` bounds the result. Noise
    correlated over lines beyond white noise's second difference (a spectral window's), or a
    resonance's curvature the FRFs share on the window, reads as shared noise: ``nu`` lower, the
    gate higher (the safe side). A Monte Carlo (``test_peak_search``): ten FRFs of independent noise
    give ``nu`` 9.1 on average (6.9-10), ten that share one noise 1.0, and pure noise then passes
    the gate at its tail probability; taken as independent, the shared noise of ten FRFs passed
    15 times the tail at 1e-2 and 103 times at 1e-3."""
    r = np.asarray(residuals)[:, lines]
    if r.shape[0] < 2 or r.shape[1] < 2:
        return None
    c = r @ r.conj().T
    power = np.real(np.diag(c))
    if np.any(power <= 0):
        return None
    coh2 = np.abs(c) ** 2 / np.outer(power, power)
    bias = 1.0 / _independent_lines(np.asarray(lines), n_f)
    rho2 = (coh2 - bias) / (1.0 - bias) if bias < 1 else np.zeros_like(coh2)
    np.fill_diagonal(rho2, 1.0)
    return rho2


def miss_noise_gate(n_frfs: float, *, median: bool = False, tail: float = SEARCH_MISS_NOISE_TAIL) -> float:
    """The least misfit over the noise for a peak to be searched, for noise spread over ``n_frfs``
    FRFs (``nu``, :func:`noise_frfs`): the level the noise alone exceeds with probability ``tail``
    (:data:`SEARCH_MISS_NOISE_TAIL`, one FRF's exponential beyond :data:`SEARCH_MIN_MISS_NOISE`).

    Where only noise is missed, the misfit ``M = sum_o |e_o|^2`` at a line is ``Gamma(nu, theta)``,
    of mean ``nu theta``; ``P(M > theta q) = tail`` at ``q = gamma.isf(tail, nu)``. The gate is ``q``
    in units of what ``M`` is divided by:

    - the noise's **mean** (the H1 random error the coherence states, summed over the FRFs,
      ``nu theta``): ``M / (nu theta) >= q / nu``; :data:`SEARCH_MIN_MISS_NOISE` for one FRF, 11.6
      for two, 4.1 for ten;
    - with ``median``, the **median** of the noise the data show around the peak
      (:func:`difference_noise_power` summed over the FRFs, of the same ``Gamma(nu, theta)`` law at
      every line: its median is ``theta gamma.median(nu)``, ``ln 2`` of the mean for one FRF, 0.839
      for two, 0.967 for ten): ``M / (theta gamma.median(nu)) >= q / gamma.median(nu)``; 28.9 for
      one FRF, 13.8 for two, 4.2 for ten. Read against the mean's gate, the median applied the tail
      probabilities 9.5e-7, 7.3e-8 and 5.9e-9 instead of 2.1e-9.

    The median of the window's lines is an estimate, and its spread over the 38 lines or so of a
    narrow peak's window lets pure noise pass the gate more often than ``tail`` where few FRFs
    carry the noise, the more so the farther the tail (Monte Carlo, ``test_peak_search``: at
    ``tail`` 1e-2, 1.73 times for one FRF, 1.33 for two, 0.86 for ten; at 1e-3, 4.0, 1.9 and 1.0).
    The gate is not widened for it (a Student-like law of the misfit over an estimated median
    would be): it is the law's level for a known median."""
    q = float(scipy.stats.gamma.isf(tail, n_frfs))
    # SEARCH_MIN_MISS_NOISE / _ONE_FRF_LEVEL is 1 but for rounding: the mean's gate of one FRF is exactly it.
    return float(SEARCH_MIN_MISS_NOISE / _ONE_FRF_LEVEL * q / (scipy.stats.gamma.median(n_frfs) if median else n_frfs))


@dataclass(frozen=True)
class LineNoise:
    """The noise a peak line's misfit is gated against (:func:`line_noise`).

    Attributes
    ----------
    noise : float or None
        The stated random error summed over the FRFs (a mean), or the median of the noise the data
        show around the line (None when nothing states it).
    n_frfs : float
        ``nu``, the FRFs the noise is spread over (:func:`noise_frfs`).
    median : bool
        ``noise`` is the median around the line, not a stated mean.
    gate : float
        :func:`miss_noise_gate` of ``n_frfs`` for that noise.
    """

    noise: float | None
    n_frfs: float
    median: bool
    gate: float


def line_noise(frequency_hz: np.ndarray, k: int, half_width_hz: float, *, random_error_power: np.ndarray | None = None,
               data_noise_power: np.ndarray | None = None, noise_residuals: np.ndarray | None = None,
               tail: float = SEARCH_MISS_NOISE_TAIL) -> LineNoise:
    """The noise of line ``k`` (a peak of half-power half-width ``half_width_hz``) and its gate, from
    the arguments of :func:`unexplained_peaks`: the stated random error at the line where it is
    finite, else the median of the data's noise on the peak's window outside its half-power band.
    Per FRF, ``nu`` is that of the FRFs' noise powers (at the line, or their own medians), with the
    correlation of their noise estimated from ``noise_residuals`` on the same window where given
    (:func:`noise_correlation`); summed over the FRFs, 1."""
    fk = float(frequency_hz[k])
    around = _around(frequency_hz, fk, half_width_hz)
    stated_frf = None if random_error_power is None else np.atleast_2d(random_error_power)
    stated = None if stated_frf is None else float(np.sum(stated_frf[:, k]))
    per_frf, median, noise = None, False, None
    if stated is not None and np.isfinite(stated):
        noise = stated
        per_frf = stated_frf[:, k] if stated_frf.shape[0] > 1 else None
    elif data_noise_power is not None and np.any(around):
        around_frf = np.atleast_2d(data_noise_power)
        median, noise = True, float(np.median(np.sum(around_frf, axis=0)[around]))
        per_frf = np.median(around_frf[:, around], axis=-1) if around_frf.shape[0] > 1 else None
    if per_frf is None:
        n_frfs = 1.0
    else:
        correlation = (None if noise_residuals is None or not np.any(around)
                       else noise_correlation(noise_residuals, np.flatnonzero(around), frequency_hz.shape[0]))
        n_frfs = noise_frfs(per_frf, correlation)
    return LineNoise(noise, n_frfs, median, miss_noise_gate(n_frfs, median=median, tail=tail))


def _second_difference(frf: np.ndarray) -> np.ndarray:
    """``H_o[k] - (H_o[k-1] + H_o[k+1]) / 2`` per FRF and line, shape ``(n_frf, n_f)`` (the ends repeat their neighbours)."""
    H = np.atleast_2d(np.asarray(frf))
    d = H[:, 1:-1] - 0.5 * (H[:, :-2] + H[:, 2:])
    if not d.shape[-1]:
        return np.zeros(H.shape, dtype=np.result_type(H, complex))
    return np.concatenate([d[..., :1], d, d[..., -1:]], axis=-1)


def difference_residuals(frf: np.ndarray) -> np.ndarray:
    """The FRFs' noise per line read off the data alone, complex, shape ``(n_frf, n_f)`` (the ends
    repeat their neighbours): ``(H_o[k] - (H_o[k-1] + H_o[k+1]) / 2) / sqrt(1.5)``; its power is
    :func:`difference_noise_power`. Neighbouring lines' residuals are correlated
    (:data:`_DIFFERENCE_LAG_CORRELATION`)."""
    return _second_difference(frf) / np.sqrt(1.5)


def difference_noise_power(frf: np.ndarray, *, per_frf: bool = False) -> np.ndarray:
    """The noise power of the FRFs per line read off the data alone, summed over the FRFs, shape
    ``(n_f,)`` (the ends repeat their neighbours): ``sum_o |H_o[k] - (H_o[k-1] + H_o[k+1]) / 2|^2 / 1.5``;
    with ``per_frf`` each FRF's, shape ``(n_frf, n_f)``.

    The second difference cancels a resonance that spans several lines to ``O((df / (zeta f))^2)``
    and leaves white noise of variance ``s^2`` per line as ``1.5 s^2``; a lightly damped peak one or
    two lines wide does not cancel, which is why :func:`unexplained_peaks` takes its median around
    a peak, the peak's half-power band left out. It does not depend on the modal model, which can
    stand far above the data beside a missing mode (the real hits at 3108.8 Hz: 13.6 times)."""
    d = np.abs(_second_difference(frf)) ** 2 / 1.5
    return d if per_frf else np.sum(d, axis=0)


def _around(frequency_hz: np.ndarray, fk: float, half_width_hz: float) -> np.ndarray:
    """The lines of a peak's window outside its half-power band (a mask, shape ``(n_f,)``)."""
    lo, hi = _window(frequency_hz, fk, half_width_hz)
    return (frequency_hz >= lo) & (frequency_hz <= hi) & (np.abs(frequency_hz - fk) > half_width_hz)


def unexplained_peaks(frequency_hz: np.ndarray, power: np.ndarray, misfit_power: np.ndarray, poles: np.ndarray, *,
                      explained_half_widths: float, synthesis_power: np.ndarray | None = None,
                      random_error_power: np.ndarray | None = None, data_noise_power: np.ndarray | None = None,
                      noise_residuals: np.ndarray | None = None, coherence: np.ndarray | None = None) -> list[Peak]:
    """The peaks to search again (module docstring), most prominent first.

    Parameters
    ----------
    frequency_hz : numpy.ndarray
        Shape ``(n_f,)``, Hz, the band's lines.
    power : numpy.ndarray
        The summed FRF on them, shape ``(n_f,)``.
    misfit_power : numpy.ndarray
        ``sum_o |H_o - fit_o|^2`` of the modal model, shape ``(n_f,)``.
    poles : numpy.ndarray
        The accepted modes' poles, rad/s, as measured.
    explained_half_widths : float
        A mode this many of its half-power half-widths from a peak, or nearer, explains it; so does
        a peak of the synthesis this many of the peak's half-widths from it.
    synthesis_power : numpy.ndarray, optional
        ``sum_o |fit_o|^2`` of the modal model, shape ``(n_f,)`` (test 3; without it, not applied).
    random_error_power : numpy.ndarray, optional
        The H1 random error power per FRF and line (NaN where unknown), shape ``(n_frf, n_f)``
        (:func:`~.mode_confirmation.h1_random_error_power` with ``per_frf``); their sum is the noise.
    data_noise_power : numpy.ndarray, optional
        :func:`difference_noise_power` of the FRFs, per FRF, shape ``(n_frf, n_f)``: where the random
        error is not known, the median of their sum around the peak stands for the noise.

    Either noise may also be given summed over the FRFs, shape ``(n_f,)``: its split unknown, it is
    gated as one FRF's (:func:`miss_noise_gate` of 1, the strictest). Given per FRF, the gate is that
    of the FRFs the noise is spread over (:func:`noise_frfs`: of the random errors at the peak line,
    of the FRFs' own medians around the peak; :func:`line_noise`).
    noise_residuals : numpy.ndarray, optional
        :func:`difference_residuals` of the FRFs, complex, shape ``(n_frf, n_f)``: the correlation of
        the FRFs' noise on the peak's window (:func:`noise_correlation`), which lowers the FRFs the
        noise is spread over where they share it (one force channel for all); without it the FRFs'
        noise is taken as independent.
    coherence : numpy.ndarray, optional
        ``|H|^2``-weighted coherence per line, shape ``(n_f,)``, where it is informative (NaN: a
        line where no FRF's coherence is known, which says nothing: test 4 is not made there).
    """
    level = 10 * np.log10(np.maximum(power, np.finfo(float).tiny))
    found, _ = scipy.signal.find_peaks(level)
    if not found.size:
        return []
    prominence = scipy.signal.peak_prominences(level, found)[0]
    df = line_spacing(frequency_hz)
    model_peaks = (np.zeros(0) if synthesis_power is None
                   else frequency_hz[scipy.signal.find_peaks(np.asarray(synthesis_power, dtype=float))[0]])
    out = []
    for k, prom in zip(found, prominence):
        fk = float(frequency_hz[k])
        if prom < SEARCH_MIN_PROMINENCE_DB or np.any(within_reach(poles, fk, half_widths=explained_half_widths, df=df)):
            continue
        half_width = _half_width(power, int(k), df)
        if np.any(np.abs(model_peaks - fk) <= explained_half_widths * half_width):
            continue  # the model has a resonance of its own here: its misfit is its error, not a missing mode
        miss = float(misfit_power[k] / power[k]) if power[k] > 0 else 0.0
        gated = line_noise(frequency_hz, int(k), half_width, random_error_power=random_error_power,
                           data_noise_power=data_noise_power, noise_residuals=noise_residuals)
        noise = gated.noise
        miss_noise = None if noise is None else (float(misfit_power[k] / noise) if noise > 0 else float("inf"))
        coh = None if coherence is None or not np.isfinite(coherence[k]) else float(coherence[k])
        if miss < SEARCH_MIN_MISS or (miss_noise is not None and miss_noise < gated.gate):
            continue
        if coh is not None and coh < SEARCH_MIN_COHERENCE:
            continue
        out.append(Peak(fk, float(prom), half_width, miss, miss_noise, coh,
                        "the noise of the data around it" if gated.median else "the random error"))
    return sorted(out, key=lambda p: -p.prominence_db)


def search_window(frequency_hz: np.ndarray, peak: Peak) -> tuple[float, float]:
    """The local diagram's window around a peak, Hz: ``max(SEARCH_WINDOW_HALF_WIDTHS`` of its
    half-widths, ``SEARCH_WINDOW_LINES`` lines) either side, inside the band."""
    return _window(frequency_hz, peak.frequency_hz, peak.half_width_hz)
