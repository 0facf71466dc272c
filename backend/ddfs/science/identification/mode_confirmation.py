"""Whether the measured FRFs confirm a stable column of the stabilisation diagram as a mode.

A column stable over a span of orders (:mod:`.pole_selection`) is a *candidate*. High model
orders make stable columns of noise poles, of smooth structure at a band edge and of a strong
resonance split over several poles; on real impact tests they outnumbered the modes an expert
keeps (20 where an expert keeps 5). The automated-EMA literature (Magalhães, Cunha & Caetano 2009;
Reynders, Houbrechts & De Roeck 2012; the PolyMAX autoselection) keeps a cluster of poles only when
more than the diagram speaks for it. Here the FRFs must confirm each candidate, by tests whose
figures for modes and for spurious columns lie an order of magnitude apart (the suite's cases:
see :class:`ConfirmationCriteria`):

1. **contribution**: the energy the candidate explains, in units of the noise power of one
   frequency line. On the candidate's window (:func:`~.local_lsfd.window_lines`) the local LSFD
   (:mod:`.local_lsfd`: the candidates that reach the window and a smooth background) is fitted
   with it and without it; the misfit's increase is divided by the noise power per line: the
   measured one where the coherence is informative (the H1 random error it states,
   :func:`h1_random_error_power`), else the one the fit with it leaves (which also holds what the
   local model lacks: a lightly damped mode beside unmodelled structure explained 10-16 of its
   lines on real hits, under a measured noise 150 times smaller). A pole fitted to noise gets one complex residue per FRF, which explains one
   line's noise power on average (for one FRF an exponential variable of mean 1: P(> 20) = 2e-9);
   a smooth contribution the background can take over explains little more; a mode explains the
   energy of its resonance.
2. **indicator**: within its half-power band (``f (1 -/+ zeta)``, at least one line either side)
   the summed FRF (:func:`~.mode_indicators.summed_frf_power`) has a peak of its own (no other
   candidate nearer to it), or the mode's own term holds a share of it: a weak mode on a strong one's flank shows no peak but owns part of the FRF
   at its resonance; a pole on a flank or a band edge owns a few per cent.
3. **coherence**: where the coherence says something (more than one average), the coherence at the
   mode (weighted by ``|H|^2`` over the FRFs and its half-power band) reaches ``min_coherence``.
   **shape** (among the modes only, on three FRFs or more): its residues are near-real, MPC at
   least ``min_mpc`` (:data:`MIN_MPC`: a lightly damped mode's residues lie on one line of the
   complex plane, a noise pole's or a cancelling term's point anywhere).
4. **one resonance, one mode**: a weaker candidate within ``merge_half_widths`` half-power
   half-widths of a stronger one, shaped alike (MAC of the residues at least ``merge_mac``) and
   without an indicator peak of its own (nearer to it than to the stronger one), is the stronger
   resonance split over two poles (a noise
   floor, leakage or a roving mass breeds them). It is merged into the stronger one and listed.

5. **located**: refined on its window (:mod:`.pole_refinement`: the mode, its neighbours that reach
   the window held, a smooth background), the best resonance lies within one half-power half-width
   of the candidate's pole, its damping below 3 times the candidate's (and as low as the lines
   resolve). A mode's does (the diagram's pole is an estimate of it, whose damping comes from
   above); a pole fitted to noise or to smooth structure runs to the bound.

Candidates that are merged are left out before the tests 1-3 are made again on the others. The
accepted poles are refined once more, among the modes only (:func:`_located`), twice over, and the
tests 1-3 made again among the modes alone (:func:`_among_modes`): a candidate that passed them only
beside columns they rejected (the demo's 346.8 Hz: 1.1e4 lines' worth of noise among the candidates,
4.9 among the modes) is dropped, the weakest first, and the others refined and judged again. The
candidates merged into a column that is rejected (by the tests 1-3 among the candidates, test 5 or
among the modes) take its place (located beside the modes and judged among them), since the
resonance they were called part of is no mode. The
local fits on the modes give each mode's quality record, and an LSFD over the band its shape and the
modal model drawn over the FRFs. Every candidate that is not a mode is listed with its reasons;
nothing is kept or dropped silently.

6. **peaks the modes do not explain**, once the order growth has ended: a local stabilisation
   diagram at each clear, coherent peak the modal model leaves unexplained gives a column that must
   pass the tests 1-5 among the accepted modes and own the peak it was searched for
   (:mod:`.peak_search`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal, Sequence

import numpy as np
import scipy.linalg

from ddfs.science.dynamics.mac import mac
from ddfs.science.identification.local_lsfd import line_spacing, local_fit, pole_term, reaching, window_lines
from ddfs.science.identification.lscf import (FrfKind, LscfError, LsfdFit, LsfdProblem, check_fields, lsfd_columns,
                                             pole_frequency_damping)
from ddfs.science.identification.mode_indicators import mpc, mpd, summed_frf_power
from ddfs.science.identification.pole_refinement import Refinement, refine_pole
from ddfs.science.identification.pole_selection import SPLIT_HALF_WIDTHS, Column, StabilisationDiagram

#: Power of the noise floor assumed where the fit leaves nothing (noise-free synthetic FRFs),
#: relative to the FRFs' own power in the window: keeps every ratio finite.
NOISE_FLOOR_RELATIVE = 1e-24
#: Reach of the two minima a peak of the indicator is measured from, in half-power half-widths
#: (three lines at least).
PEAK_BASE_HALF_WIDTHS = 3.0
#: Least modal phase collinearity (:func:`~.mode_indicators.mpc`) of a mode's residues, judged among
#: the modes (its quality record as reported: beside no rejected column) on :data:`MIN_MPC_FRFS`
#: FRFs or more.
#:
#: Why: a lightly damped structure's modes are near-real, so a mode's residues over the FRFs lie on
#: one line of the complex plane (MPC 1) but for their noise, while the residues of a pole fitted to
#: noise, or of one of two terms that cancel each other, point anywhere: for ``n`` independent
#: circular residues ``E|sum r^2|^2 / (sum |r|^2)^2 = 2 / (n + 1)`` (0.18 for 10 FRFs, 0.5 for 3).
#: The automated-EMA literature keeps a cluster as a physical mode only when its shape is near-real
#: (Reynders, Houbrechts & De Roeck 2012, "Fully automated (operational) modal analysis", MSSP 29:
#: MPC and MPD among the features that separate physical from spurious poles; the PolyMAX
#: autoselection uses MPC/MPD alike). 0.5 is ``(l1 - l2) / (l1 + l2) = 0.71`` of the residues'
#: scatter matrix: the scatter across the shape's line 41 % of that along it (``sqrt(l2 / l1)``).
#: A structure with strongly non-proportional damping (local dampers) has complex modes: set
#: ``min_mpc`` 0 there.
#:
#: Margins, the MPC among the modes of every true mode (``tests/science/identification``, before the
#: test existed; ``/tmp`` dumps quoted in the commit): synthetic cases 0.964 and more (the dominant
#: mode of ``dominant_mode_frfs``; roving set 0.999, weak-beside-strong and low-coherence 1.0), the
#: demo's 25 hammer records 0.999 and more, the real beam 0.91 (901 Hz), the ruler's expert modes
#: 0.76 (972.4 Hz for 968.9 Hz; the others 0.86-0.99). Columns it rejects on the ruler (a hold-out,
#: seen before this test was written): 0.005-0.47. Not judged among the candidates: beside noise
#: columns with large opposite residues a true mode's residues scatter (the weak 532 Hz mode of
#: ``weak_beside_strong_frfs``: MPC 0.57 there, 1.0 among the modes).
MIN_MPC = 0.5
#: Least number of FRFs the shape test (:data:`MIN_MPC`) is made on: from 3, a noise pole's expected
#: MPC, ``2 / (n + 1)``, is at the floor or below; with 2 it is 0.67, above it, so the test tells noise
#: from a mode only from 3 FRFs. (With 2 FRFs, a true mode beside a close one the model lacks yet, the
#: peak search's 1137/1145 Hz pair at order 10, had 0.48.) One residue is collinear with itself (MPC 1).
MIN_MPC_FRFS = 3

Verdict = Literal["accepted", "picked", "rejected", "merged", "not stable", "beyond n_modes"]


@dataclass(frozen=True)
class ConfirmationCriteria:
    """What the data must show for a candidate to be a mode (module docstring).

    The figures quoted are the suite's cases (``tests/science/identification``: three synthetic
    sets with noise, the real beam FRFs, the demo's sweeps).

    Attributes
    ----------
    min_contribution : float
        Least energy the mode explains, in lines' worth of noise power (default 20). Against the
        noise the fit leaves, modes gave 75 (a weak mode of the real beam) to 6e7; noise and edge
        poles -11 to 4.4. Against the measured noise (coherent data) the real hits' modes gave 3.7e3
        to 7.7e5 and their rejected columns 31 to 4e4: there the other tests decide. Among the modes
        alone (:func:`_among_modes`) the suite's modes gave 68 and more, the demo's 28 and more, and
        the demo's column on a flank at 346.8 Hz 4.9.
    min_share : float
        Least share of the summed FRF in its half-power band (RMS ratio of the mode's term to the
        measured FRFs), unless it has a peak there (default 0.05). Modes without a peak of their own
        0.08 and more, judged among the modes alone as they are reported (:func:`_among_modes`; the
        demo's 0.23); poles on flanks 0.003-0.03. Near misses of the cluster rule without a peak held
        4.3-5.6 % on the real hits' order-64 diagrams, on both sides of it: a share alone does not keep
        the order growing (:func:`awaits_order`).
    min_peak_db : float
        Prominence of a peak of the summed FRF that counts as the mode's own (default 3 dB; noise
        ripple on a resonance flank is a few tenths).
    min_coherence : float
        Least coherence at the mode where it is informative (default 0.5: the input explains at
        least half of the response power there).
    min_mpc : float
        Least MPC of the mode's residues among the modes, on :data:`MIN_MPC_FRFS` FRFs or more
        (default :data:`MIN_MPC`: its principle and margins).
    merge_half_widths : float
        A weaker candidate this many half-power half-widths of a stronger one from it, or nearer,
        may be the same resonance (default 1.5; split poles lay 0.65-1.4 apart, the suite's two
        modes 4 % apart 4 half-widths).
    merge_mac : float
        ... when its residues' MAC with the stronger one's is at least this (default 0.5).
    refine : bool
        Refine the accepted poles on the data (:mod:`.pole_refinement`).
    search_peaks : bool
        Search the peaks the accepted modes do not explain (:func:`~.peak_search.search_unexplained_peaks`).
    """

    min_contribution: float = 20.0
    min_share: float = 0.05
    min_peak_db: float = 3.0
    min_coherence: float = 0.5
    min_mpc: float = MIN_MPC
    merge_half_widths: float = SPLIT_HALF_WIDTHS
    merge_mac: float = 0.5
    refine: bool = True
    search_peaks: bool = True

    def __post_init__(self) -> None:
        check_fields(self, {">= 0": ("min_contribution", "min_share", "min_peak_db", "min_coherence", "merge_half_widths"),
                            "[0, 1]": ("min_coherence", "merge_mac", "min_share", "min_mpc")})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ModeQuality:
    """What the diagram and the data say of one mode or candidate.

    Attributes
    ----------
    n_stable_orders, n_orders, span_orders : int
        Orders at which its column is fully stable, holds a pole stable in frequency, and spans
        (0 without a column: a picked pole off every column).
    frequency_std_hz, damping_std : float or None
        Spread over the column's stable orders.
    mpc : float
        Modal phase collinearity of its residues (1: a real mode).
    mpd_deg : float or None
        Mean phase deviation, degrees; None with one FRF (one component has no phase scatter).
    contribution : float or None
        Energy it explains in its window, in lines' worth of noise power.
    share : float or None
        Its share of the summed FRF in its half-power band.
    indicator_peak_db : float or None
        Prominence of the summed FRF's peak in its half-power band, dB; None: no peak there.
    indicator_peak_hz : float or None
        Where that peak is, Hz.
    coherence : float or None
        Coherence at the mode; None where it says nothing (no coherence, or one average).
    """

    n_stable_orders: int = 0
    n_orders: int = 0
    span_orders: int = 0
    frequency_std_hz: float | None = None
    damping_std: float | None = None
    mpc: float = 0.0
    mpd_deg: float | None = None
    contribution: float | None = None
    share: float | None = None
    indicator_peak_db: float | None = None
    indicator_peak_hz: float | None = None
    coherence: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {k: (None if v is None else (int(v) if isinstance(v, (int, np.integer)) else float(v)))
                for k, v in asdict(self).items()}


@dataclass(frozen=True)
class Candidate:
    """A column of the diagram (or a picked pole) judged against the data.

    Attributes
    ----------
    frequency_hz, damping_ratio : float
        Of the mode (refined when accepted), window-corrected.
    pole : complex
        rad/s, window-corrected.
    residue : numpy.ndarray
        Complex, shape ``(n_frf,)``: LSFD residues (of the last fit it took part in).
    quality : ModeQuality
    verdict : str
        ``accepted`` / ``picked`` (a mode), or why not: ``rejected``, ``merged``, ``not stable``,
        ``beyond n_modes``.
    reasons : tuple of str
        Sentences naming the failed tests and their figures (empty for an accepted mode of the
        diagram; for one found by the peak search, how it was found).
    found_by : str
        ``diagram`` (a column of the global diagram) or ``peak search``
        (:func:`~.peak_search.search_unexplained_peaks`).
    """

    frequency_hz: float
    damping_ratio: float
    pole: complex
    residue: np.ndarray
    quality: ModeQuality
    verdict: Verdict
    reasons: tuple[str, ...] = ()
    found_by: str = "diagram"

    @property
    def is_mode(self) -> bool:
        return self.verdict in ("accepted", "picked")


@dataclass(frozen=True)
class Confirmation:
    """Modes and candidates of one diagram.

    Attributes
    ----------
    modes : tuple of Candidate
        Accepted (or picked) modes by frequency.
    candidates : tuple of Candidate
        Everything else that was stable somewhere, by frequency, each with its reasons.
    fit : LsfdFit or None
        LSFD of the modes over the band (their residues in ``modes`` order), None without modes;
        the modes' own residues (``Candidate.residue``) are those of their local fits.
    notes : tuple of str
    promising : tuple of float
        Frequencies (Hz) of columns the data would confirm but the diagram does not call stable
        (yet): a higher order may make them modes.
    awaited : tuple of float
        Those of ``promising`` whose summed FRF has a peak of its own (:func:`awaits_order`): the
        automatic order growth waits for these only.
    """

    modes: tuple[Candidate, ...]
    candidates: tuple[Candidate, ...]
    fit: LsfdFit | None
    notes: tuple[str, ...] = ()
    promising: tuple[float, ...] = ()
    awaited: tuple[float, ...] = ()

    def poles(self) -> np.ndarray:
        """The modes' poles, rad/s, window-corrected."""
        return np.array([m.pole for m in self.modes], dtype=np.complex128)


@dataclass
class _Data:
    """The band's lines, the measured FRFs on them and their coherence, for the tests."""

    f: np.ndarray
    H: np.ndarray
    coherence: np.ndarray | None  # (n_frf, n_f) on the band's lines, None when not informative
    kind: FrfKind
    n_averages: int | None = None
    df: float = field(init=False)
    power: np.ndarray = field(init=False)
    random_error_power_per_frf: np.ndarray | None = field(init=False)  # (n_frf, n_f): the peak search's gate needs the split
    random_error_power: np.ndarray | None = field(init=False)  # (n_f,): their sum, the noise the tests judge against
    # band_model_less: scaled columns and norms per pole (None: residual terms), their products, the data stacked
    _columns: dict[complex | None, tuple[np.ndarray, np.ndarray]] = field(init=False, default_factory=dict, repr=False)
    _inner: dict[tuple, np.ndarray] = field(init=False, default_factory=dict, repr=False)
    _rhs: np.ndarray | None = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        self.df = line_spacing(self.f)
        self.power = summed_frf_power(self.H)
        self.random_error_power_per_frf = (None if self.coherence is None or not self.n_averages or self.n_averages < 2
                                           else h1_random_error_power(self.H, self.coherence, self.n_averages, per_frf=True))
        self.random_error_power = (None if self.random_error_power_per_frf is None
                                   else np.sum(self.random_error_power_per_frf, axis=0))

    @classmethod
    def on_band(cls, frequency_hz, frf, f_min: float, f_max: float, coherence, kind: FrfKind,
                n_averages: int | None = None) -> "_Data":
        f = np.asarray(frequency_hz, dtype=np.float64)
        band = (f >= f_min) & (f <= f_max) & (f > 0) & np.all(np.isfinite(frf), axis=0)
        return cls(f[band], np.asarray(frf)[:, band], None if coherence is None else np.asarray(coherence, dtype=float)[:, band], kind,
                   n_averages)

    def half_band(self, f_r: float, zeta: float) -> np.ndarray:
        return np.abs(self.f - f_r) <= max(zeta * f_r, self.df)

    def band_model_less(self, poles: np.ndarray, left_out: Sequence[int], window: np.ndarray) -> np.ndarray:
        """The band's LSFD of ``poles`` (as measured, with both residual terms: the fit of
        :class:`~.lscf.LsfdProblem` on these lines) on the ``window``'s lines, less the terms of the
        poles ``left_out`` (indices into ``poles``): shape ``(n_frf, n_w)``.

        :func:`_located` asks it for every mode at every sweep of every refinement among the modes
        (1,466 times on the ruler, a quarter of the extraction's time under a profiler), each time with
        one pole moved since the call before. Each pole's two columns over the band (scaled to unit
        norm, as the fit scales them) and their products with the other columns and with the data are
        computed once (:meth:`_scaled_columns`, :meth:`_products`), so a call costs the new pole's
        products and a Cholesky factor of the normal equations; their solution is the QR's to
        ``eps cond(gram)`` (1e-12 at :data:`BAND_FIT_GRAM_DIRECT_MAX`; the ruler's modes 200, with the
        columns they drop 1,700). Worse conditioned, the normal equations are corrected twice by the
        residual (each correction gains a factor ``eps cond(gram)``); beyond
        :data:`BAND_FIT_GRAM_COND_MAX`, the fit is ``lstsq``'s, as LsfdProblem's (which cuts small
        singular values). The model is evaluated on the window alone."""
        n_lines = self.f.shape[0]
        if n_lines < 4:  # LsfdProblem refuses it, saying why
            LsfdProblem(self.f, self.H, poles, f_min=float(self.f[0]), f_max=float(self.f[-1]), kind=self.kind)
        keys = [complex(s) for s in np.ravel(poles)] + [None]  # None: the residual terms
        n_unknowns = 2 * len(keys)
        if 2 * n_lines < n_unknowns:
            raise LscfError(f"{n_lines} lines cannot determine {n_unknowns} LSFD unknowns")
        gram = np.empty((n_unknowns, n_unknowns))
        projected = np.empty((n_unknowns, self.H.shape[0]))
        for i, p in enumerate(keys):
            row = self._products(p, keys[i:])
            gram[2 * i : 2 * i + 2, 2 * i :] = row[:, :-self.H.shape[0]]
            gram[2 * i :, 2 * i : 2 * i + 2] = row[:, :-self.H.shape[0]].T
            projected[2 * i : 2 * i + 2] = row[:, -self.H.shape[0]:]
        eigenvalues = np.linalg.eigvalsh(gram)
        if eigenvalues[0] > eigenvalues[-1] / BAND_FIT_GRAM_DIRECT_MAX:
            coef = scipy.linalg.cho_solve(scipy.linalg.cho_factor(gram), projected)
        else:
            scaled, rhs = np.hstack([self._scaled_columns(p)[0] for p in keys]), self._band_rhs()
            if eigenvalues[0] > eigenvalues[-1] / BAND_FIT_GRAM_COND_MAX:
                cholesky = scipy.linalg.cho_factor(gram)
                coef = scipy.linalg.cho_solve(cholesky, projected)
                for _ in range(2):
                    coef += scipy.linalg.cho_solve(cholesky, scaled.T @ (rhs - scaled @ coef))
            else:
                coef, *_ = np.linalg.lstsq(scaled, rhs, rcond=None)
        keep = np.ones(n_unknowns, dtype=bool)
        for i in left_out:
            keep[2 * i : 2 * i + 2] = False
        lines = np.flatnonzero(window)
        at = np.concatenate([lines, n_lines + lines])
        window_columns = np.hstack([self._scaled_columns(p)[0][at] for p in keys])[:, keep]
        model = window_columns @ coef[keep]  # (2 n_w, n_frf): [re; im]
        return (model[: lines.shape[0]] + 1j * model[lines.shape[0] :]).T

    def _scaled_columns(self, pole: complex | None) -> tuple[np.ndarray, np.ndarray]:
        """Pole ``pole``'s two LSFD columns over the band (None: the residual terms'), ``[re; im]``
        (shape ``(2 n_f, 2)``) as :class:`~.lscf.LsfdProblem` makes them, scaled to unit norm, and
        their norms; kept for the poles asked for again."""
        kept = self._columns.get(pole)
        if kept is None:
            if len(self._columns) >= BAND_COLUMNS_KEPT:
                self._columns.clear()
                self._inner.clear()
            pair = (lsfd_columns(self.f, np.zeros(0, complex), self.kind) if pole is None
                    else lsfd_columns(self.f, np.array([pole]), self.kind, lower_residual=False, upper_residual=False))
            block = np.vstack([pair.real, pair.imag])
            norms = np.linalg.norm(block, axis=0)
            norms[norms == 0] = 1.0
            kept = self._columns[pole] = (block / norms, norms)
        return kept

    def _products(self, pole: complex | None, others: Sequence[complex | None]) -> np.ndarray:
        """The products of ``pole``'s scaled columns with those of ``others`` and with the data
        (shape ``(2, 2 len(others) + n_frf)``), each pair computed once."""
        own = self._scaled_columns(pole)[0]
        blocks = []
        for q in others:
            block = self._inner.get((pole, q))
            if block is None:
                block = own.T @ self._scaled_columns(q)[0]
                self._inner[(pole, q)], self._inner[(q, pole)] = block, block.T
            blocks.append(block)
        with_data = self._inner.get((pole, "data"))
        if with_data is None:
            with_data = self._inner[(pole, "data")] = own.T @ self._band_rhs()
        return np.hstack(blocks + [with_data])

    def _band_rhs(self) -> np.ndarray:
        if self._rhs is None:
            self._rhs = np.vstack([self.H.real.T, self.H.imag.T])
        return self._rhs


#: Largest condition number of the Gram matrix of the scaled LSFD columns (the square of theirs) at
#: which :meth:`_Data.band_model_less` takes the normal equations' solution as it is ...
BAND_FIT_GRAM_DIRECT_MAX = 1e4
#: ... and at which it corrects it by the residual; above it the fit is ``lstsq``'s, as
#: :class:`~.lscf.LsfdProblem`'s.
BAND_FIT_GRAM_COND_MAX = 1e9
#: Poles whose band columns :meth:`_Data.band_model_less` keeps (about 100 kB each on the ruler's band).
BAND_COLUMNS_KEPT = 256


def h1_random_error_power(frf: np.ndarray, coherence: np.ndarray, n_averages: int, *, per_frf: bool = False) -> np.ndarray:
    """The variance of the H1 estimate summed over the FRFs, per line (shape ``(n_f,)``; with
    ``per_frf`` each FRF's, shape ``(n_frf, n_f)``): the noise the measurement itself states.

    Bendat & Piersol (Random Data, 4th ed., eqs. 9.65 and 9.67): the normalised random error of
    ``|H1|`` and the standard deviation of its phase (rad) are both ``sqrt(1 - g2) / (|g| sqrt(2 n))``
    for ``n`` averages and coherence ``g2``, so the complex estimate scatters by
    ``E|dH|^2 = (1 - g2) / (n g2) |H|^2``. A coherence of 0 beside an FRF that is not 0 says the
    line is all noise (infinite variance); both 0 (a line nothing excites) say nothing: NaN there, as
    where any FRF's coherence is NaN (not measured: not a coherence of 0).
    Shapes: ``frf, coherence (n_frf, n_f)``.
    """
    g2 = np.clip(np.asarray(coherence, dtype=float), 0.0, 1.0)
    power = np.abs(frf) ** 2
    ratio = np.where(g2 > 0, (1.0 - g2) / (n_averages * np.where(g2 > 0, g2, 1.0)), np.inf)
    known = ((g2 > 0) | (power > 0)) & ~np.isnan(g2)
    each = np.where(known, ratio * np.where(known, power, 1.0), np.nan)
    return each if per_frf else np.sum(each, axis=0)


def _indicator_peak(data: _Data, f_r: float, zeta: float) -> tuple[float | None, float | None]:
    """The largest local maximum of the summed FRF in the half-power band: its prominence (dB,
    over the higher of the minima either side within :data:`PEAK_BASE_HALF_WIDTHS`) and its
    frequency (Hz); ``(None, None)`` when there is none."""
    f, power = data.f, data.power
    idx = np.flatnonzero(data.half_band(f_r, zeta))
    idx = idx[(idx > 0) & (idx < f.shape[0] - 1)]
    peaks = idx[(power[idx] > power[idx - 1]) & (power[idx] >= power[idx + 1])]
    if not peaks.size:
        return None, None
    k = int(peaks[np.argmax(power[peaks])])
    reach = max(PEAK_BASE_HALF_WIDTHS * zeta * f_r, 3 * data.df)
    left = power[(f >= f[k] - reach) & (f <= f[k])].min()
    right = power[(f >= f[k]) & (f <= f[k] + reach)].min()
    base = max(left, right)
    return (float(10 * np.log10(power[k] / base)) if base > 0 else float("inf")), float(f[k])


def _nearest_pole(poles: np.ndarray, use: np.ndarray, r: int, frequency_hz: float) -> int:
    """Which of the poles in ``use`` (and ``r``) lies nearest ``frequency_hz`` in natural frequency."""
    candidates = np.flatnonzero(use | (np.arange(poles.shape[0]) == r))
    fn, _ = pole_frequency_damping(poles[candidates])
    return int(candidates[int(np.argmin(np.abs(fn - frequency_hz)))])


def weighted_coherence(coherence: np.ndarray, frf: np.ndarray, axis: int | None = None) -> np.ndarray:
    """The ``|H|^2``-weighted mean of ``coherence`` over ``axis`` (None: all; 0: the FRFs, per line),
    shapes ``coherence, frf (n_frf, n_f)``. A non-finite coherence (not measured: ingest accepts it
    with a warning) has zero weight, so one NaN line does not make the whole mean NaN, which no
    ``<`` test fails; NaN where no line of finite coherence and non-zero ``|H|`` is left."""
    known = np.isfinite(coherence)
    weight = np.where(known, np.abs(frf) ** 2, 0.0)
    total = np.sum(weight, axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, np.sum(np.where(known, coherence, 0.0) * weight, axis=axis) / total, np.nan)


def _coherence_at(data: _Data, band: np.ndarray) -> float | None:
    if data.coherence is None:
        return None
    value = float(weighted_coherence(data.coherence[:, band], data.H[:, band]))
    return value if np.isfinite(value) else None


def _quality(data: _Data, poles: np.ndarray, use: np.ndarray, r: int, column: Column | None, *,
             tails: bool = False) -> tuple[ModeQuality, np.ndarray]:
    """The quality record of pole ``r`` (as measured) among the poles in ``use``, and its residues
    (of the local fit with the others that reach its window; with ``tails``, among modes, also
    those whose tails bend there)."""
    fn, zeta = (float(v[0]) for v in pole_frequency_damping(poles[r : r + 1]))
    window = window_lines(data.f, fn, zeta, df=data.df)
    near = use & reaching(data.f[window], poles, tails=tails)
    near[r] = True
    local = np.flatnonzero(near)
    with_it = local_fit(data.f[window], data.H[:, window], poles[local], data.kind)
    without = local_fit(data.f[window], data.H[:, window], poles[local[local != r]], data.kind)
    floor = NOISE_FLOOR_RELATIVE * float(np.mean(data.power[window]))
    # The noise a pole must explain more than: the measured one (the H1 random error the coherence
    # states) where the coherence is informative, else what the fit with it leaves.
    stated = np.zeros(0) if data.random_error_power is None else data.random_error_power[window]
    stated = stated[np.isfinite(stated)]  # a line of infinite variance says nothing of the others' noise
    measured_noise = float(np.mean(stated)) if stated.size else with_it.noise_power
    noise = max(measured_noise, floor, np.finfo(float).tiny)
    residue = with_it.residues[:, int(np.flatnonzero(local == r)[0])]
    band = data.half_band(fn, zeta)
    measured = float(np.sum(data.power[band]))
    own = pole_term(data.f[band], complex(poles[r]), residue, data.kind)
    share = float(np.sqrt(np.sum(np.abs(own) ** 2) / measured)) if measured > 0 else 0.0
    peak_db, peak_hz = _indicator_peak(data, fn, zeta)
    if peak_hz is not None and _nearest_pole(poles, use, r, peak_hz) != r:
        # A wide half-power band can hold a neighbour's peak (the demo's 9.5 %-damped pole at 297.5 Hz
        # held the 308.7 Hz mode's, 19 dB): a peak is a pole's own only when no other pole is nearer.
        peak_db = peak_hz = None
    return ModeQuality(
        n_stable_orders=column.n_full_orders if column else 0, n_orders=column.n_orders if column else 0,
        span_orders=column.span_orders if column else 0,
        frequency_std_hz=column.frequency_std_hz if column else None, damping_std=column.damping_std if column else None,
        mpc=mpc(residue), mpd_deg=mpd(residue) if residue.shape[0] > 1 else None,
        contribution=float(np.sum(without.misfit_power) - np.sum(with_it.misfit_power)) / noise, share=share,
        indicator_peak_db=peak_db, indicator_peak_hz=peak_hz, coherence=_coherence_at(data, band),
    ), residue


def _judge(data: _Data, poles: np.ndarray, columns: list[Column | None], use: np.ndarray, *,
           tails: bool = False) -> tuple[list[ModeQuality], np.ndarray]:
    """Every test on each pole in ``use`` (poles as measured: half-power bands and windows as the
    data show the resonances)."""
    qualities: list[ModeQuality] = [ModeQuality()] * poles.shape[0]
    residues = np.zeros((data.H.shape[0], poles.shape[0]), dtype=np.complex128)
    for r in np.flatnonzero(use):
        qualities[r], residues[:, r] = _quality(data, poles, use, int(r), columns[r], tails=tails)
    return qualities, residues


def _failures(q: ModeQuality, criteria: ConfirmationCriteria, *, among_modes_frfs: int = 0) -> list[str]:
    """Sentences for the tests 1-3 a candidate fails (empty: confirmed). ``among_modes_frfs``: its
    record was made among the modes (beside no rejected column) on this many FRFs; from
    :data:`MIN_MPC_FRFS` of them its shape is judged too (:data:`MIN_MPC`)."""
    out = []
    if q.contribution is not None and q.contribution < criteria.min_contribution:
        out.append(f"it explains {q.contribution:.3g} lines' worth of noise power, below min_contribution = "
                   f"{criteria.min_contribution:g}: a pole fitted to noise or to what other terms describe")
    if not _has_peak(q, criteria) and q.share is not None and q.share < criteria.min_share:
        out.append(f"the summed FRF has no peak in its half-power band and it holds {100 * q.share:.2g} % of it there, "
                   f"below min_share = {100 * criteria.min_share:g} %")
    if q.coherence is not None and q.coherence < criteria.min_coherence:
        out.append(f"the coherence at the mode is {q.coherence:.2f}, below min_coherence = {criteria.min_coherence:g}")
    if among_modes_frfs >= MIN_MPC_FRFS and q.mpc < criteria.min_mpc:
        out.append(f"its residues' MPC among the modes is {q.mpc:.2f}, below min_mpc = {criteria.min_mpc:g}: not the "
                   "near-real shape of a lightly damped mode")
    return out


def _has_peak(q: ModeQuality, criteria: ConfirmationCriteria) -> bool:
    """The summed FRF has a peak of at least ``min_peak_db`` in the candidate's half-power band."""
    return q.indicator_peak_db is not None and q.indicator_peak_db >= criteria.min_peak_db


def _own_peak(q: ModeQuality, f_own: float, f_other: float, criteria: ConfirmationCriteria) -> bool:
    """The candidate has a peak of the indicator, nearer to it than to the other candidate."""
    return (_has_peak(q, criteria)
            and abs(q.indicator_peak_hz - f_own) < abs(q.indicator_peak_hz - f_other))


def _merge_into(i: int, j: int, f: np.ndarray, z: np.ndarray, residues: np.ndarray, qualities: Sequence[ModeQuality],
                criteria: ConfirmationCriteria) -> str:
    """A sentence when weaker candidate ``j`` is stronger candidate ``i``'s resonance split over two poles, else ''."""
    half = z[i] * f[i]
    apart = abs(f[j] - f[i]) / half if half > 0 else np.inf
    shape = float(mac(residues[:, i], residues[:, j])[0, 0])
    if apart <= criteria.merge_half_widths and shape >= criteria.merge_mac and not _own_peak(qualities[j], f[j], f[i], criteria):
        return (f"part of the stronger resonance at {f[i]:.4g} Hz ({apart:.2f} of its half-power half-widths away, "
                f"MAC {shape:.2f}, no peak of its own): one mode split over two poles")
    return ""


def _candidate(pole: complex, residue: np.ndarray, quality: ModeQuality, verdict: Verdict,
               reasons: Sequence[str] = ()) -> Candidate:
    fn, zeta = pole_frequency_damping(np.array([pole]))
    return Candidate(float(fn[0]), float(zeta[0]), complex(pole), residue, quality, verdict, tuple(reasons))


def _merged(poles: np.ndarray, qualities: list[ModeQuality], residues: np.ndarray,
            criteria: ConfirmationCriteria) -> dict[int, tuple[int, str]]:
    """Candidates that are a stronger one's resonance split over two poles, strongest first: each
    with the candidate it is merged into and why."""
    fn, zeta = pole_frequency_damping(poles)
    merged: dict[int, tuple[int, str]] = {}
    kept: list[int] = []
    for j in np.argsort([-q.contribution for q in qualities], kind="stable"):
        into, why = next(((i, w) for i in kept if (w := _merge_into(i, int(j), fn, zeta, residues, qualities, criteria))), (-1, ""))
        if why:
            merged[int(j)] = (into, why)
        else:
            kept.append(int(j))
    return merged


def _located(data: _Data, poles: np.ndarray, r: int, use: np.ndarray, max_damping: float, *, modes: bool = False,
             held: np.ndarray | None = None) -> Refinement:
    """Pole ``r`` refined on its window (:mod:`.pole_refinement`).

    A candidate (the test of whether the data locate it) is refined with the poles in ``use`` held
    whose half-power band reaches its window widened by one of its own half-power half-widths either
    side: a mode just outside the window bends the flank the window holds (the virtual bench's
    372.6 Hz mode beside one at 328.8 Hz, 2 % each, ran to the bound without it), while a mode
    farther away leaves a tail the background takes up. A mode (its final value) is refined on the data less every other mode's
    term and the residual terms of the band's LSFD of the modes in ``use``: the other modes' tails
    exactly as the modal model has them (the local background takes up what that model leaves).
    ``held`` (modes only): poles of terms the data hold that are not modes (:func:`~.peak_search.search_unexplained_peaks`),
    fitted with the modes over the band and, where they reach the window, held in its local model.
    """
    fn, zeta = (float(v[0]) for v in pole_frequency_damping(poles[r : r + 1]))
    window = window_lines(data.f, fn, zeta, df=data.df)
    if not modes:
        held = use.copy()
        held[r] = False
        others = poles[held]
        half = max(zeta * fn, data.df)
        others = others[reaching(np.array([data.f[window][0] - half, data.f[window][-1] + half]), others)]
        return refine_pole(data.f[window], data.H[:, window], complex(poles[r]), others, kind=data.kind, max_damping=max_damping)
    held = np.zeros(0, complex) if held is None else np.asarray(held, dtype=np.complex128)
    n_use = int(np.count_nonzero(use))
    k = int(np.count_nonzero(use[:r]))
    inside = reaching(data.f[window], held)
    refitted = [k] + [n_use + int(j) for j in np.flatnonzero(inside)]
    others_terms = data.band_model_less(np.concatenate([poles[use], held]), refitted, window)
    return refine_pole(data.f[window], data.H[:, window] - others_terms, complex(poles[r]), held[inside],
                       kind=data.kind, max_damping=max_damping)


#: Sweeps of the refinement over the modes. The first starts each window from the diagram's pole
#: and holds the neighbours where the diagram put them; the second starts from the refined poles,
#: so neither the window's lines nor the held neighbours depend on where the diagram's median fell
#: (which the last digits of the linear algebra move: after one sweep a weak mode's refined
#: frequency still followed its start by 1e-5).
REFINEMENT_SWEEPS = 2


def _refine_all(data: _Data, poles: np.ndarray, order: Sequence[int], max_damping: float, *, modes: bool,
                sweeps: int = REFINEMENT_SWEEPS) -> tuple[np.ndarray, dict[int, Refinement]]:
    """The poles of ``order`` (strongest first) refined one after the other, each with the others
    of ``order`` held at their latest value, ``sweeps`` times; a pole the data do not locate keeps
    its diagram value (its first sweep's verdict is the one reported). ``modes``: the poles are the
    accepted modes (neighbours' tails held, see :func:`~.local_lsfd.reaching`); else candidates,
    whose test this is."""
    start = poles.copy()
    poles = poles.copy()
    use = np.zeros(poles.shape[0], dtype=bool)
    use[list(order)] = True
    results: dict[int, Refinement] = {}
    for sweep in range(sweeps):
        for r in order:
            if sweep and results[r].bounded:
                continue
            result = _located(data, poles, r, use, max_damping, modes=modes)
            if sweep == 0 or not result.bounded:
                poles[r] = result.pole if result.refined else (poles[r] if sweep else start[r])
            results.setdefault(r, result)
    return poles, results


def _unlocated(refinement: Refinement) -> str:
    return (f"the data do not locate it: {refinement.note.replace(': the diagram', ', so the diagram')}"
            if refinement.bounded else "")


#: The reason of a near miss of the cluster rule that the data would confirm.
NEAR_MISS_CONFIRMED = "the data would confirm it: pick it, or lower min_stable_orders or min_cluster_fraction"


def awaits_order(q: ModeQuality, criteria: ConfirmationCriteria) -> bool:
    """A near miss the data would confirm is worth a higher order only when the summed FRF has a
    peak of its own in its half-power band (``min_peak_db``; no other pole nearer to it).

    Why: the order grows to give each resonance the data show a stable column. A peak is such a
    resonance; a near miss the data confirm by its share alone (test 2) is not one the data show:
    on the real hits' order-64 diagrams (``bench/bench_modes_real_change.py``, each 4-of-5 subset)
    such near misses, broad columns of 2.6-9 % damping on flanks, held 4.3-5.6 % of the summed FRF,
    on both sides of ``min_share`` (5 %). Without hit 3 the one at 3381.6 Hz (8.5 %) held 5.2 %
    and kept the growth going to order 160, where 8 columns of noise passed every test on the one
    FRF; without hit 4 the same column held 4.8 % and the growth stopped at 64 with no spurious
    mode. The growth's end then hung on a share inside the spread of noise columns. A near miss
    with no peak is still listed with the reason that the data would confirm it (pick it); a clear
    peak the modes leave unexplained is searched for once the growth has ended
    (:mod:`.peak_search`)."""
    return _has_peak(q, criteria)


def _unstable_candidates(data: _Data, diagram: StabilisationDiagram, shift: float, modes: np.ndarray,
                         criteria: ConfirmationCriteria) -> tuple[list[Candidate], list[float], list[float]]:
    """The near misses of the cluster rule (named in the diagram's warnings) as candidates, each
    tested against the data with the modes (as measured) that reach its window; the frequencies
    of those the data would confirm (a column the diagram may yet make stable at a higher order);
    and of those among them the order growth waits for (:func:`awaits_order`)."""
    out, promising, awaited = [], [], []
    for k in diagram.near_misses:
        c = diagram.columns[k]
        poles = np.concatenate([[c.pole - shift], modes])
        everyone = np.ones(poles.shape[0], dtype=bool)
        q, residue = _quality(data, poles, everyone, 0, c)
        reasons = [f"its column is present at {c.n_orders} of the {c.span_orders} orders since it appeared "
                   f"(min_stable_orders = {diagram.criteria.min_stable_orders}, min_cluster_fraction = "
                   f"{diagram.criteria.min_cluster_fraction:g})"]
        failed = _failures(q, criteria, among_modes_frfs=data.H.shape[0])  # beside the modes only
        if not failed and criteria.refine:
            failed = [w for w in [_unlocated(_located(data, poles, 0, everyone, diagram.criteria.max_damping))] if w]  # its test
        if failed:
            reasons += failed
        else:
            reasons.append(NEAR_MISS_CONFIRMED)
            promising.append(c.frequency_hz)
            if awaits_order(q, criteria):
                awaited.append(c.frequency_hz)
        out.append(_candidate(c.pole, residue, q, "not stable", reasons))
    return out, promising, awaited


def confirm_modes(frequency_hz: np.ndarray, frf: np.ndarray, diagram: StabilisationDiagram, *, kind: FrfKind,
                  criteria: ConfirmationCriteria, coherence: np.ndarray | None = None, n_modes: int | None = None,
                  n_averages: int | None = None) -> Confirmation:
    """The modes the FRFs confirm among the diagram's stable columns (or the user's picked poles).

    Parameters
    ----------
    frequency_hz : numpy.ndarray
        Shape ``(n_f,)``, Hz.
    frf : numpy.ndarray
        Complex, shape ``(n_frf, n_f)``.
    diagram : StabilisationDiagram
        Its ``selected`` columns are the candidates (its ``picked`` poles, when given, the modes).
    kind : {'receptance', 'mobility', 'accelerance'}
    criteria : ConfirmationCriteria
    coherence : numpy.ndarray, optional
        Shape ``(n_frf, n_f)``: each FRF's coherence, only where it is informative (more than one
        average); None otherwise.
    n_modes : int, optional
        Keep at most this many accepted modes, those that explain the most.
    n_averages : int, optional
        Averages behind the FRFs: with the coherence, the measured noise each candidate's
        contribution is judged against (:func:`h1_random_error_power`); without, the fit's.

    Returns
    -------
    Confirmation
    """
    shift = 1.0 / diagram.window_tau_s if diagram.window_tau_s is not None else 0.0  # the data show the window's damping
    picked = diagram.picked is not None
    columns: list[Column | None] = ([diagram.column_of(p) for p in diagram.picked] if picked
                                    else [diagram.columns[k] for k in diagram.selected])
    corrected = diagram.picked if picked else np.array([c.pole for c in columns], dtype=np.complex128)
    data = _Data.on_band(frequency_hz, frf, diagram.f_min_hz, diagram.f_max_hz, coherence, kind, n_averages)
    if not corrected.size:
        unstable, promising, awaited = (([], [], []) if picked
                                        else _unstable_candidates(data, diagram, shift, np.zeros(0, complex), criteria))
        return Confirmation((), tuple(unstable), None, promising=tuple(promising), awaited=tuple(awaited))
    measured = corrected - shift
    if picked:
        return _confirm_picked(data, diagram, columns, corrected, measured, criteria)
    use = np.ones(corrected.shape[0], dtype=bool)
    qualities, residues = _judge(data, measured, columns, use)
    merged = _merged(measured, qualities, residues, criteria)
    as_merged = {j: _candidate(corrected[j], residues[:, j], qualities[j], "merged", (why,)) for j, (_, why) in merged.items()}
    out: list[Candidate] = []
    use = np.array([r not in merged for r in range(corrected.shape[0])])
    if merged:
        first_q, first_residues = qualities, residues
        qualities, residues = _judge(data, measured, columns, use)
        for j in merged:  # a merged candidate judged again in place of a rejected one keeps these
            qualities[j], residues[:, j] = first_q[j], first_residues[:, j]
    passed, rejected = [], []
    for r in np.flatnonzero(use):
        failed = _failures(qualities[r], criteria)
        if failed:
            out.append(_candidate(corrected[r], residues[:, r], qualities[r], "rejected", failed))
            rejected.append(int(r))
        else:
            passed.append(int(r))
    passed.sort(key=lambda r: -qualities[r].contribution)
    if criteria.refine and passed:
        _, located = _refine_all(data, measured, passed, diagram.criteria.max_damping, modes=False, sweeps=1)
        lost = [r for r in passed if located[r].bounded]
        out += [_candidate(corrected[r], residues[:, r], qualities[r], "rejected", (_unlocated(located[r]),)) for r in lost]
        rejected += lost
        passed = [r for r in passed if r not in lost]
    # A column the tests 1-3 or 5 reject is no mode either: the candidates merged into it take its place,
    # as they take the place of one the tests among the modes drop (_among_modes).
    merged_into = {j: (into, as_merged[j]) for j, (into, _) in merged.items()}
    in_place: dict[int, int] = {}
    for r in sorted(rejected, key=lambda r: -qualities[r].contribution):
        heirs, lost_heirs = _in_place_of(data, measured, r, passed, merged_into, criteria, diagram.criteria.max_damping)
        in_place.update({j: r for j in heirs + list(lost_heirs)})
        out += lost_heirs.values()
        passed = sorted(passed + heirs, key=lambda p: -qualities[p].contribution)
    passed, poles, notes, final_q, weak, judged_again = _among_modes(data, measured, corrected, passed, columns, criteria,
                                                                     diagram.criteria.max_damping, merged_into, in_place)
    out += weak + [c for j, c in as_merged.items() if j not in judged_again]
    if n_modes is not None and len(passed) > n_modes:
        passed, final_q, beyond = _n_modes_kept(data, corrected, poles, passed, columns, qualities, residues, n_modes, criteria)
        out += beyond
    accepted = poles[passed]
    unstable, promising, awaited = _unstable_candidates(data, diagram, shift, accepted, criteria)
    candidates = tuple(sorted(out + unstable, key=lambda c: c.frequency_hz))
    if not passed:
        return Confirmation((), candidates, None, promising=tuple(promising), awaited=tuple(awaited))
    modes, fit = _accepted_modes(data, diagram, accepted, shift, final_q)
    return Confirmation(modes, candidates, fit, tuple(notes), tuple(promising), tuple(awaited))


#: The first words of the reasons of a mode whose quality record among the modes as they are
#: reported (after ``n_modes`` or the peak search changed them) fails the tests (:func:`_final_modes`).
FINAL_NOTE = "its quality record among the modes as they are reported fails the tests"


def _final_modes(data: _Data, poles: np.ndarray, columns: Sequence[Column | None], criteria: ConfirmationCriteria
                 ) -> tuple[list[int], list[ModeQuality], dict[int, tuple[ModeQuality, np.ndarray, list[str]]]]:
    """The final check of the modes (``poles`` as measured), made whoever found them: each one's quality record among the modes (neighbours' tails held, as
    reported) must pass the tests 1-3; the weakest that fails is dropped and the others judged again
    (where they are: the poles are not refined again), until none fails, as :func:`_among_modes`
    does with the band's modes.

    Returns the kept modes (indices into ``poles``), their quality records (in that order) and the
    dropped ones: index -> (quality record, residues, failed tests).
    """
    keep = list(range(poles.shape[0]))
    dropped: dict[int, tuple[ModeQuality, np.ndarray, list[str]]] = {}
    while keep:
        qualities, residues = _judge(data, poles[keep], [columns[k] for k in keep], np.ones(len(keep), dtype=bool), tails=True)
        failing = {i: why for i in range(len(keep)) if (why := _failures(qualities[i], criteria, among_modes_frfs=data.H.shape[0]))}
        if not failing:
            return keep, qualities, dropped
        i = min(failing, key=lambda i: qualities[i].contribution)
        dropped[keep[i]] = (qualities[i], residues[:, i], failing[i])
        keep = keep[:i] + keep[i + 1:]
    return keep, [], dropped


def _n_modes_kept(data: _Data, corrected: np.ndarray, poles: np.ndarray, passed: list[int], columns: list[Column | None],
                  qualities: list[ModeQuality], residues: np.ndarray, n_modes: int, criteria: ConfirmationCriteria
                  ) -> tuple[list[int], list[ModeQuality], list[Candidate]]:
    """The ``n_modes`` modes of ``passed`` (strongest first) that explain the most and pass the final
    check among them (:func:`_final_modes`), each with its quality record among them, and the others
    as candidates with their reasons.

    The strongest ``n_modes`` are checked; each one the check drops (:data:`FINAL_NOTE`) frees a place
    for the next of ``passed``, and the set is checked again, until ``n_modes`` pass or none is left.
    Before, the first cut was final: on the z hit of ``ddfs demo`` at Z_g 300 mm, X_g 400 mm with the
    flank column at 346.8 Hz among the modes and n_modes = 2, the check dropped it (3.3 lines' worth of
    noise beside 326.9 Hz) and one mode was reported, while 126.1 Hz, which passed, was called
    "beyond n_modes".
    """
    trial, rest = passed[:n_modes], passed[n_modes:]
    out: list[Candidate] = []
    while True:
        keep, final_q, failed = _final_modes(data, poles[trial], [columns[r] for r in trial], criteria)
        out += [_candidate(corrected[trial[k]], residue, q, "rejected", [FINAL_NOTE] + why) for k, (q, residue, why) in failed.items()]
        trial = [trial[k] for k in keep]
        if not failed or not rest:
            break
        trial += rest[:len(failed)]
        rest = rest[len(failed):]
        trial.sort(key=passed.index)  # strongest first, as passed
    why = f"n_modes = {n_modes} keeps the {n_modes} that explain the most"
    if len(out):
        why += f" and pass the tests among them ({len(out)} stronger failed them: {FINAL_NOTE})"
    out += [_candidate(corrected[r], residues[:, r], qualities[r], "beyond n_modes", (why,)) for r in rest]
    return trial, final_q, out


#: The first words of the reasons of a candidate that passed the tests among the candidates but
#: fails them among the modes (:func:`_among_modes`).
AMONG_MODES_NOTE = ("it passed the tests beside the columns they rejected, but not among the modes alone (the model "
                    "it would be reported in)")
#: The first words of the reasons of a candidate merged into one that the tests then rejected (among
#: the candidates, test 5 or :func:`_among_modes`), which fails the tests among the modes in its place.
IN_PLACE_NOTE = ("it was merged into a column that the tests then rejected; judged in its place among the modes, it "
                 "fails them too")


def _among_modes(data: _Data, measured: np.ndarray, corrected: np.ndarray, passed: list[int], columns: list[Column | None],
                 criteria: ConfirmationCriteria, max_damping: float,
                 merged_into: dict[int, tuple[int, Candidate]] | None = None, in_place: dict[int, int] | None = None
                 ) -> tuple[list[int], np.ndarray, list[str], list[ModeQuality] | None, list[Candidate], set[int]]:
    """The candidates that passed the tests 1-3 among all the candidates, judged again among the
    modes alone (refined, neighbours' tails held: the quality record each mode is reported with),
    the weakest that fails dropped and the others refined and judged again, until none fails.

    The candidates merged into a dropped one (``merged_into``: merged candidate -> the one it was
    merged into, and its candidate as merged) were called part of a resonance that is no mode: they
    take its place, each located as test 5 locates a candidate (beside the modes) and then judged
    among the modes with the others (:func:`_in_place_of`). One that passes is a mode (a note says
    whose place it took); one that fails says so (:data:`IN_PLACE_NOTE`, naming the dropped column)
    instead of naming a mode that is not there. ``in_place`` (merged candidate -> the column it was
    merged into): those already in ``passed`` in the place of a column the tests 1-3 or 5 rejected
    among the candidates.

    Beside columns the tests reject, a candidate's local fit can owe its figures to them: a pole and
    its rejected neighbours with large opposite residues (ill-conditioned) make each one's removal
    look costly. On the z hit of ``ddfs demo`` at Z_g 300 mm, X_g 400 mm the column at 346.8 Hz, on the smooth flank between the modes at 326.9 and 447.6 Hz with noise
    columns at 339.8 and 354.9 Hz beside it, explained 1.1e4 lines' worth of noise and held 17 % of
    the summed FRF among the candidates; among the modes alone 4.9 and 0.29 % (no peak), and its
    refinement ran to the bound. The suite's modes, judged so, explain 68 or more (the demo's 28 or
    more; ``min_contribution`` 20) and hold 8 % or more where they have no peak (the demo's 23 %;
    ``min_share`` 5 %).

    Returns the modes' indices (strongest first; a merged candidate in the place of the one it was
    merged into), their poles (refined when ``criteria.refine``), the refinement's notes, the modes'
    quality records (``passed`` order; None without modes), the dropped candidates with their
    reasons and the merged candidates judged again (modes now, or among the dropped).
    """
    dropped: list[Candidate] = []
    in_place = dict(in_place or {})  # merged candidate judged again -> the dropped one it was merged into
    while True:
        poles, located = (_refine_all(data, measured, passed, max_damping, modes=True) if criteria.refine and passed
                          else (measured.copy(), {}))
        if not passed:
            return passed, poles, [], None, dropped, set(in_place)
        qualities, residues = _judge(data, poles[passed], [columns[r] for r in passed], np.ones(len(passed), dtype=bool), tails=True)
        failing = {k: why for k in range(len(passed))
                   if (why := _failures(qualities[k], criteria, among_modes_frfs=data.H.shape[0]))}
        if not failing:
            notes = [f"{pole_frequency_damping(measured[r:r + 1])[0][0]:.4g} Hz: {located[r].note}"
                     for r in passed if r in located and located[r].note]
            notes += [f"{_hz(measured, j):.4g} Hz: a mode in the place of the column at {_hz(measured, i):.4g} Hz it was merged "
                      "into, which the tests rejected" for j, i in in_place.items() if j in passed]
            return passed, poles, notes, qualities, dropped, set(in_place)
        # The weakest first: a mode beside it may fail only because it takes part of that mode's resonance.
        k = min(failing, key=lambda k: qualities[k].contribution)
        r = passed[k]
        first = _in_place_reasons(measured, in_place[r]) if r in in_place else [AMONG_MODES_NOTE]
        dropped.append(_candidate(corrected[r], residues[:, k], qualities[k], "rejected", first + failing[k]))
        heirs, lost = _in_place_of(data, measured, r, passed[:k] + passed[k + 1:], merged_into or {}, criteria, max_damping)
        in_place.update({j: r for j in heirs + list(lost)})
        dropped += list(lost.values())
        passed = passed[:k] + heirs + passed[k + 1:]


def _hz(poles: np.ndarray, r: int) -> float:
    return float(pole_frequency_damping(poles[r : r + 1])[0][0])


def _in_place_reasons(measured: np.ndarray, dropped: int) -> list[str]:
    return [IN_PLACE_NOTE, f"the column at {_hz(measured, dropped):.4g} Hz it was merged into is no mode"]


def _in_place_of(data: _Data, measured: np.ndarray, dropped: int, modes: list[int], merged_into: dict[int, tuple[int, Candidate]],
                 criteria: ConfirmationCriteria, max_damping: float) -> tuple[list[int], dict[int, Candidate]]:
    """The candidates merged into ``dropped`` (strongest first) that the data locate beside ``modes``
    (test 5, as the candidates' own), to be judged among the modes in its place; and those the data
    do not locate, as candidates with their reasons (their figures as merged). The located ones'
    figures are then the modes' (tests 1-3 among the modes alone): a split pole was never judged
    beside the candidates."""
    heirs, lost = [], {}
    for j, (into, merged) in merged_into.items():
        if into != dropped:
            continue
        if criteria.refine:
            use = np.zeros(measured.shape[0], dtype=bool)
            use[modes + [j]] = True
            why = _unlocated(_located(data, measured, j, use, max_damping))
            if why:
                lost[j] = replace(merged, verdict="rejected", reasons=tuple(_in_place_reasons(measured, dropped) + [why]))
                continue
        heirs.append(j)
    return heirs, lost


def _confirm_picked(data: _Data, diagram: StabilisationDiagram, columns: list[Column | None], corrected: np.ndarray,
                    measured: np.ndarray, criteria: ConfirmationCriteria) -> Confirmation:
    """The user's picked poles are the modes, whatever the tests say; each one the data do not
    confirm says so, with the tests it failed."""
    qualities, residues = _judge(data, measured, columns, np.ones(corrected.shape[0], dtype=bool))
    modes = [_candidate(p, residues[:, r], qualities[r], "picked",
                        _failures(qualities[r], criteria, among_modes_frfs=data.H.shape[0])) for r, p in enumerate(corrected)]
    notes = [f"the picked pole at {m.frequency_hz:.4g} Hz is not confirmed by the data: {'; '.join(m.reasons)}"
             for m in modes if m.reasons]
    return Confirmation(tuple(modes), (), _band_fit(data, measured, diagram), tuple(notes))


def _by_frequency(poles: np.ndarray) -> np.ndarray:
    """The order of ``poles`` by natural frequency (``|s|``), the order the modes are reported in."""
    return np.argsort(np.abs(poles), kind="stable")


def _accepted_modes(data: _Data, diagram: StabilisationDiagram, accepted: np.ndarray, shift: float,
                    qualities: list[ModeQuality]) -> tuple[tuple[Candidate, ...], LsfdFit]:
    """The accepted poles (as measured) as modes in order of natural frequency, with their final
    quality records (``qualities``, in ``accepted`` order, each passing the tests: :func:`_among_modes`
    or :func:`_final_modes` made them) and the band's LSFD fit whose residues are their shapes."""
    order = _by_frequency(accepted)
    fit = _band_fit(data, accepted[order], diagram)
    # The shapes are the band's LSFD residues, the modal model drawn over the FRFs; a local fit's
    # background takes part of a lightly damped mode's residue with it (real beam: MPC 0.9 instead of 0.99).
    final_q = [replace(qualities[k], mpc=mpc(fit.residues[:, i]), mpd_deg=mpd(fit.residues[:, i]) if fit.residues.shape[0] > 1 else None)
               for i, k in enumerate(order)]
    modes = tuple(_candidate(accepted[k] + shift, fit.residues[:, i], final_q[i], "accepted") for i, k in enumerate(order))
    return modes, fit


def _band_fit(data: _Data, poles: np.ndarray, diagram: StabilisationDiagram) -> LsfdFit:
    """The modal model over the whole band (LSFD with residual terms), to draw over the FRFs."""
    return LsfdProblem(data.f, data.H, poles, f_min=diagram.f_min_hz, f_max=diagram.f_max_hz, kind=data.kind).fit()
