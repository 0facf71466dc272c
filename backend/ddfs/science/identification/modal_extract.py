"""Modal parameters (frequency, damping, shape, MPC, MPD) from measured FRFs: the ``modal_extract`` entry point.

Two methods: ``"lscf"`` (default) and ``"peak"`` (:mod:`ddfs.science.identification.peak_picking`:
half-power damping). The paper's modal test (section 3.2, Tables 3-4) reports natural frequencies
from hammer FRFs; this is where they come from.

LSCF, step by step (each a function below):

1. **band** (:func:`default_band`): the one given, else the measured band with usable coherence
   (lines whose coherence, smoothed over a few lines, reaches ``min_coherence``), else, without
   informative coherence (none, or one average: then it is exactly 1), every line above 0 Hz;
2. **poles** over model orders (:class:`~ddfs.science.identification.lscf.LscfEstimator`) and
   their **stabilisation diagram** (:mod:`ddfs.science.identification.pole_selection`): the stable
   columns are the candidates;
3. **confirmation** by the data (:mod:`ddfs.science.identification.mode_confirmation`): what each
   candidate explains above the noise, its share of the summed FRF, the coherence there, split
   resonances merged; the accepted poles refined on the data; LSFD for the shapes;
4. **order**: without ``max_order`` the diagram grows through :data:`AUTO_ORDERS` (up to what the
   band's lines and the normal equations carry) until the accepted modes stop changing between two
   steps (as many, frequencies within ``frequency_tol``, damping within twice ``damping_tol``) and
   no column the data would confirm, with a peak of its own in the summed FRF, became short of
   stable at the last step (:func:`~ddfs.science.identification.mode_confirmation.awaits_order`);
   when that never happens, the result says which modes were still moving. With ``max_order`` the
   diagram is built to that order only.

5. **peaks the modes do not explain**, once the order is settled (converged or not):
   :func:`~ddfs.science.identification.peak_search.search_unexplained_peaks` looks again,
   on a local diagram, where a clear, coherent peak of the summed FRF is missed by the modal model
   (:mod:`ddfs.science.identification.residual_peaks`); a column found there is a mode only if it
   passes the same confirmation, and says how it was found (its ``reasons``, ``found_by``).

Poles picked by the user (``poles``) replace the automatic selection: LSFD runs on exactly those
(their quality is still measured, and a pick the data do not confirm is named in ``warnings``).

Shapes are reported per FRF channel, normalised so that the largest component is ``1 + 0j``
(relative amplitudes and phases; the absolute scale needs a driving point and is not reported).
For one input the channel is the output name; for several inputs it is ``"<out>__<in>"``.
Damping from exponentially windowed data is corrected when ``window_tau_s`` is given (the pole
moves by ``+1 / tau``, see :func:`ddfs.science.identification.lscf.remove_exponential_window`).

Every mode carries a quality record and every candidate that is not a mode its reasons; every
result that reports fewer modes than the data seem to hold says why in ``warnings``. The numbers
go through one BLAS thread (:func:`ddfs.science.blas.single_threaded_blas`): eighty small
eigenproblems and hundreds of small least squares gain nothing from a second thread and lose a lot
on a busy host.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Sequence

import numpy as np
import scipy.ndimage

from ddfs.science.blas import single_threaded_blas
from ddfs.science.dynamics.mac import mac
from ddfs.science.errors import InvalidInput
from ddfs.science.identification.lscf import FrfKind, LscfEstimator, pole_frequency_damping, remove_exponential_window
from ddfs.science.identification.mode_confirmation import (Candidate, Confirmation, ConfirmationCriteria, ModeQuality,
                                                           confirm_modes, weighted_coherence)
from ddfs.science.identification.mode_indicators import mpc, mpd
from ddfs.science.identification.peak_picking import pick_peaks
from ddfs.science.identification.peak_search import search_unexplained_peaks
from ddfs.science.identification.pole_refinement import pole_from_frequency_damping
from ddfs.science.identification.pole_selection import StabilisationDiagram, StabilityCriteria, hz_list, stabilisation_diagram

__all__ = ["AUTO_ORDERS", "ModalExtractError", "ExtractedMode", "ModalExtraction", "default_band", "extract_modes",
           "pole_from_frequency_damping"]

# Orders the automatic diagram grows through; it stops at the first step whose accepted modes equal
# the previous step's. 32 carries 16 modes, enough for most bands; 160 is the ceiling.
AUTO_ORDERS = (32, 48, 64, 96, 128, 160)
#: Lines over which the coherence is smoothed (running median) before the default band is read
#: off it, at least: an anti-resonance's narrow dip does not end the band.
COHERENCE_SMOOTHING_LINES = 9
#: Coherence from one average is exactly 1; above this it is taken for one average's.
ONE_AVERAGE_COHERENCE = 1.0 - 1e-9


class ModalExtractError(InvalidInput):
    """Invalid arguments for modal extraction."""


@dataclass(frozen=True)
class ExtractedMode:
    """One identified mode, or one candidate that the data did not confirm.

    Attributes
    ----------
    frequency_hz : float
        Undamped natural frequency ``|s| / (2 pi)``, Hz.
    damping_ratio : float
        ``-Re(s) / |s|``, window-corrected.
    shape : dict
        Channel -> complex component, largest component ``1 + 0j``.
    mpc : float
        Modal phase collinearity of the shape (1 for a real mode).
    mpd : float
        Mean phase deviation of the shape, degrees (0 for a real mode, and for one channel).
    frequency_std_hz, damping_std : float or None
        Spread (standard deviation) over the stable orders of the mode's column; None when the
        mode has no column (peak picking, or a picked pole off every column).
    n_stable_orders : int
        Orders at which the mode's column is fully stable (0 without a column).
    quality : ModeQuality or None
        What the diagram and the data say of it (None for peak picking).
    verdict : str
        ``accepted`` or ``picked`` for a mode; for a candidate why not (``rejected``, ``merged``,
        ``not stable``, ``beyond n_modes``); ``peak`` for peak picking.
    reasons : tuple of str
        The failed tests with their figures (a candidate's), or a picked pole's; for a mode found by
        the peak search, how it was found.
    found_by : str
        ``diagram`` (a column of the band's diagram), ``peak search`` (a column of a local diagram
        at a peak the diagram's modes did not explain, :func:`~.peak_search.search_unexplained_peaks`),
        or ``peak`` for peak picking.
    """

    frequency_hz: float
    damping_ratio: float
    shape: dict[str, complex]
    mpc: float
    mpd: float = 0.0
    frequency_std_hz: float | None = None
    damping_std: float | None = None
    n_stable_orders: int = 0
    quality: ModeQuality | None = None
    verdict: str = "accepted"
    reasons: tuple[str, ...] = ()
    found_by: str = "diagram"

    def to_dict(self) -> dict[str, Any]:
        return {
            "frequency_hz": float(self.frequency_hz),
            "damping_ratio": float(self.damping_ratio),
            "shape": {k: [float(v.real), float(v.imag)] for k, v in self.shape.items()},
            "mpc": float(self.mpc),
            "mpd_deg": float(self.mpd),
            "frequency_std_hz": self.frequency_std_hz,
            "damping_std": self.damping_std,
            "n_stable_orders": int(self.n_stable_orders),
            "quality": None if self.quality is None else self.quality.to_dict(),
            "verdict": self.verdict,
            "reasons": list(self.reasons),
            "found_by": self.found_by,
        }


@dataclass(frozen=True)
class ModalExtraction:
    """Result of :func:`extract_modes`.

    Attributes
    ----------
    modes : tuple of ExtractedMode
        The modes (accepted or picked), by ascending frequency: what is "measured".
    method : str
        ``"lscf"`` or ``"peak"``.
    stabilisation : StabilisationDiagram or None
        The LSCF diagram (None for peak picking).
    f_min_hz, f_max_hz : float
    window_tau_s : float or None
    warnings : tuple of str
        Why modes the data seem to hold were not reported, limits met; empty when all is clear.
    auto_mac : numpy.ndarray
        Shape ``(n_modes, n_modes)``: MAC between the modes' shapes (1 on the diagonal); empty
        with one channel, where every MAC is 1 and says nothing.
    max_order : int or None
        Highest model order of the diagram (LSCF).
    fit_frequency_hz, fit_frf : numpy.ndarray or None
        The LSFD fit over the band (LSCF only): frequency lines (Hz) and the modal model's FRFs,
        shape ``(n_frf, n_band)``, to draw over the measured ones.
    candidates : tuple of ExtractedMode
        Stable columns that are not modes, each with its verdict and reasons (LSCF only).
    band_source : str
        Where the band came from.
    coherence_informative : bool
        Whether coherence was given with more than one average behind it (the band and the modes'
        coherence test used it).
    converged : bool or None
        Whether the automatic order growth found the same modes at two steps (None with ``max_order``).
    """

    modes: tuple[ExtractedMode, ...]
    method: str
    stabilisation: StabilisationDiagram | None
    f_min_hz: float
    f_max_hz: float
    window_tau_s: float | None
    warnings: tuple[str, ...] = ()
    auto_mac: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    max_order: int | None = None
    fit_frequency_hz: np.ndarray | None = None
    fit_frf: np.ndarray | None = None
    candidates: tuple[ExtractedMode, ...] = ()
    band_source: str = "given"
    coherence_informative: bool = False
    converged: bool | None = None
    accepted_columns: tuple[int, ...] = ()

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def damping_ratios(self) -> np.ndarray:
        return np.array([m.damping_ratio for m in self.modes])

    def _stabilisation_dict(self) -> dict[str, Any]:
        if self.stabilisation is None:
            return {"method": self.method, "f_min_hz": self.f_min_hz, "f_max_hz": self.f_max_hz,
                    "window_tau_s": self.window_tau_s, "orders": [], "columns": [],
                    "selected": [{"order": None, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio} for m in self.modes],
                    "selection": "peaks", "warnings": list(self.warnings)}
        d = self.stabilisation.to_dict()
        if self.stabilisation.picked is None:
            # The diagram's stable columns were candidates; what it draws as selected are the modes.
            for k, col in enumerate(d["columns"]):
                col["selected"] = k in self.accepted_columns
            d["selected"] = [{"order": d["columns"][k]["order"] if k is not None else None, "frequency_hz": m.frequency_hz,
                              "damping_ratio": m.damping_ratio} for k, m in zip(self._mode_columns(), self.modes)]
        return d

    def _mode_columns(self) -> list[int | None]:
        if self.stabilisation is None:
            return [None] * len(self.modes)
        out = []
        for m in self.modes:
            if m.found_by != "diagram":  # a local diagram's column: none of the band's diagram
                out.append(None)
                continue
            col = self.stabilisation.column_of(complex(pole_from_frequency_damping(m.frequency_hz, m.damping_ratio)))
            out.append(next((k for k, c in enumerate(self.stabilisation.columns) if c is col), None))
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "modes": [m.to_dict() for m in self.modes],
            "candidates": [c.to_dict() for c in self.candidates],
            "stabilisation": self._stabilisation_dict(),
            "warnings": list(self.warnings),
            "auto_mac": self.auto_mac.tolist(),
            "max_order": self.max_order,
            "band": {"f_min_hz": self.f_min_hz, "f_max_hz": self.f_max_hz, "source": self.band_source},
            "coherence_informative": self.coherence_informative,
            "converged": self.converged,
        }


def _normalised_shape(vector: np.ndarray, names: Sequence[str]) -> dict[str, complex]:
    k = int(np.argmax(np.abs(vector)))
    unit = vector / vector[k] if vector[k] != 0 else vector
    return {name: complex(v) for name, v in zip(names, unit)}


def _frf_matrix(f: np.ndarray, H: np.ndarray, channel_names: Sequence[str] | None) -> tuple[np.ndarray, list[str]]:
    """FRFs as ``(n_frf, n_f)`` and one unique name per FRF."""
    if f.ndim != 1:
        raise ModalExtractError(f"frequency_hz must be 1-D, got shape {f.shape}")
    if H.shape[-1] != f.shape[0]:
        raise ModalExtractError(f"H has {H.shape[-1]} lines, frequency_hz has {f.shape[0]}")
    if H.ndim == 3:
        default = [f"out{o + 1}" if H.shape[1] == 1 else f"out{o + 1}__in{i + 1}" for o in range(H.shape[0]) for i in range(H.shape[1])]
        frf = H.reshape(-1, f.shape[0])
    elif H.ndim in (1, 2):
        frf = np.atleast_2d(H)
        default = [f"frf{k + 1}" for k in range(frf.shape[0])]
    else:
        raise ModalExtractError(f"H must be 1-, 2- or 3-D, got shape {H.shape}")
    names = list(channel_names) if channel_names is not None else default
    if len(names) != frf.shape[0] or len(set(names)) != len(names):
        raise ModalExtractError(f"need {frf.shape[0]} unique channel names, got {names}")
    return frf, names


def _informative_coherence(coherence, frf: np.ndarray, n_averages: int | None) -> tuple[np.ndarray | None, str]:
    """The coherence per FRF when it says something, else None, and a sentence when it does not."""
    if coherence is None:
        return None, ""
    c = np.asarray(coherence, dtype=np.float64)
    if c.ndim == 1:
        c = c[None, :]
    if c.shape[-1] != frf.shape[1] or c.shape[0] not in (1, frf.shape[0]):
        raise ModalExtractError(f"coherence must be (n_f,) or (n_frf, n_f) = {frf.shape}, got {c.shape}")
    c = np.broadcast_to(c, frf.shape)
    finite = np.isfinite(c)
    one_average = n_averages == 1 or (finite.any() and bool(np.all(c[finite] >= ONE_AVERAGE_COHERENCE)))
    if one_average:
        return None, ("the FRFs come from one average: their coherence is exactly 1 whatever the noise and says "
                      "nothing, so neither the band nor the modes were judged by it")
    if not finite.any():
        return None, ""
    return c, ""  # a NaN line is not measured: unknown (zero weight in every mean), not a coherence of 0


def default_band(frequency_hz: np.ndarray, frf: np.ndarray, coherence: np.ndarray | None, *,
                 min_coherence: float) -> tuple[float, float, str]:
    """The band to analyse when none is given: ``(f_min, f_max, where it came from)``.

    The lines above 0 Hz with finite FRFs; with informative coherence, from the first to the last
    line whose coherence (the ``|H|^2``-weighted mean over the FRFs, smoothed by a running median
    over :data:`COHERENCE_SMOOTHING_LINES` lines or 1 % of the lines) reaches ``min_coherence``.
    """
    f = np.asarray(frequency_hz, dtype=np.float64)
    usable = (f > 0) & np.all(np.isfinite(frf), axis=0)
    if np.count_nonzero(usable) < 4:
        raise ModalExtractError("fewer than 4 finite FRF lines above 0 Hz: no band to analyse")
    source = "the measured band (no informative coherence)"
    if coherence is not None:
        c = np.where(usable, weighted_coherence(coherence, frf, axis=0), 0.0)
        width = max(COHERENCE_SMOOTHING_LINES, f.shape[0] // 100) | 1
        smooth = scipy.ndimage.median_filter(np.nan_to_num(c), size=width, mode="nearest")
        good = usable & (smooth >= min_coherence)
        if np.count_nonzero(good) < 4:
            raise ModalExtractError(f"the coherence reaches {min_coherence:g} on fewer than 4 lines: no usable band; "
                                    "give f_min and f_max to analyse the FRFs anyway")
        usable = good
        source = f"the measured band where the coherence reaches {min_coherence:g}"
    lines = f[usable]
    return float(lines[0]), float(lines[-1]), source


def _check_arguments(f: np.ndarray, f_min: float, f_max: float, n_modes, window_tau_s, max_order, method: str) -> None:
    if method not in ("lscf", "peak"):
        raise ModalExtractError(f"method must be 'lscf' or 'peak', got {method!r}")
    if not (np.isfinite(f_min) and np.isfinite(f_max) and 0 <= f_min < f_max):
        raise ModalExtractError(f"need 0 <= f_min < f_max, got f_min={f_min}, f_max={f_max}")
    if f_max > f.max() or f_min < f.min():
        raise ModalExtractError(f"band [{f_min}, {f_max}] Hz exceeds the data [{f.min()}, {f.max()}] Hz")
    if n_modes is not None and n_modes < 1:
        raise ModalExtractError(f"n_modes must be >= 1, got {n_modes}")
    if window_tau_s is not None and not window_tau_s > 0:
        raise ModalExtractError(f"window_tau_s must be > 0 s, got {window_tau_s}")
    if max_order is not None and max_order < 2:
        raise ModalExtractError(f"max_order must be >= 2, got {max_order}")


def _picked_poles(poles, f_min: float, f_max: float, method: str) -> np.ndarray | None:
    """The user's poles by natural frequency, checked to be stable and in the band."""
    if poles is None:
        return None
    picked = np.atleast_1d(np.asarray(poles, dtype=np.complex128))
    picked = picked[np.argsort(np.abs(picked))]
    fp, zp = pole_frequency_damping(picked)
    if picked.size == 0 or np.any(picked.imag <= 0) or np.any(zp <= 0) or np.any((fp < f_min) | (fp > f_max)):
        raise ModalExtractError(
            f"picked poles must be stable, in the upper half plane and inside [{f_min:g}, {f_max:g}] Hz; got "
            + ", ".join(f"{a:.4g} Hz / {b:.3g}" for a, b in zip(fp, zp)))
    if method != "lscf":
        raise ModalExtractError("picked poles need method 'lscf' (LSFD on the given poles)")
    return picked


def _same_modes(a: np.ndarray, b: np.ndarray, criteria: StabilityCriteria) -> bool:
    """Two sets of modes' poles agree: as many, frequencies within ``frequency_tol``, damping ratios
    within twice ``damping_tol`` (a weak mode's damping creeps down with the order until the model
    carries it; between consecutive orders it stays within tolerance)."""
    if a.shape != b.shape:
        return False
    a, b = a[np.argsort(np.abs(a))], b[np.argsort(np.abs(b))]
    fa, za = pole_frequency_damping(a)
    fb, zb = pole_frequency_damping(b)
    return bool(np.all(np.abs(fa - fb) <= criteria.frequency_tol * np.minimum(fa, fb))
                and np.all(np.abs(za - zb) <= 2 * criteria.damping_tol * np.minimum(za, zb)))


def _moving(last: np.ndarray, previous: np.ndarray, criteria: StabilityCriteria) -> str:
    """Which modes changed between the last two steps of the order growth."""
    fl, _ = pole_frequency_damping(last)
    fp, _ = pole_frequency_damping(previous)
    new = [f for f in fl if not np.any(np.abs(fp - f) <= criteria.frequency_tol * f)]
    gone = [f for f in fp if not np.any(np.abs(fl - f) <= criteria.frequency_tol * f)]
    kept = [f for f in fl if f not in new]
    parts = []
    if new:
        parts.append("new at the last step: " + hz_list(new))
    if gone:
        parts.append("gone at the last step: " + hz_list(gone))
    if not parts:
        parts.append("frequency or damping still moving among " + hz_list(kept))
    return "; ".join(parts)


@dataclass(frozen=True)
class _Step:
    """One order of the growth: its diagram and what the data confirm on it."""

    diagram: StabilisationDiagram
    confirmation: Confirmation


def _step(f, frf, estimator: LscfEstimator, order: int, stability: StabilityCriteria, confirmation: ConfirmationCriteria,
          kind: FrfKind, coherence, n_modes, picked, n_averages=None) -> _Step:
    diagram = stabilisation_diagram(estimator.orders(2, order), criteria=stability, f_min=estimator.f_min, f_max=estimator.f_max,
                                    window_tau_s=estimator.window_tau_s, picked=picked)
    return _Step(diagram, confirm_modes(f, frf, diagram, kind=kind, criteria=confirmation, coherence=coherence, n_modes=n_modes,
                                          n_averages=n_averages))


def _newly_promising(latest: _Step, before: _Step, criteria: StabilityCriteria) -> list[float]:
    """Columns the data would confirm, with a peak of their own, that are short of stable at the
    latest step and were not so at the step before: one more step may make them modes (one that
    stays short is listed, not waited for; one without a peak is listed and never waited for,
    :func:`~.mode_confirmation.awaits_order`)."""
    old = np.array(before.confirmation.awaited)
    return [f for f in latest.confirmation.awaited if not np.any(np.abs(old - f) <= criteria.frequency_tol * f)]


def _grow(f, frf, estimator: LscfEstimator, stability, confirmation, kind, coherence, n_modes, picked,
          n_averages=None) -> tuple[_Step, list[str], bool]:
    """Grow the diagram through AUTO_ORDERS until the accepted modes stop changing."""
    steps = sorted(set([n for n in AUTO_ORDERS if n < estimator.max_order] + [min(AUTO_ORDERS[-1], estimator.max_order)]))
    latest = before = None
    for n in steps:
        latest, before = _step(f, frf, estimator, n, stability, confirmation, kind, coherence, n_modes, picked, n_averages), latest
        if (before is not None and not _newly_promising(latest, before, stability)
                and _same_modes(latest.confirmation.poles(), before.confirmation.poles(), stability)):
            return latest, [], True
    if before is None:  # one step only: nothing to compare with
        return latest, [], False
    moving = _moving(latest.confirmation.poles(), before.confirmation.poles(), stability)
    if _same_modes(latest.confirmation.poles(), before.confirmation.poles(), stability):
        moving = "columns the data confirm but the diagram does not call stable: " + hz_list(_newly_promising(latest, before, stability))
    return latest, [f"the accepted modes were still changing at the highest order tried ({steps[-1]}): {moving}; "
                    "check the diagram or set max_order"], False


def _as_mode(c: Candidate, names: Sequence[str]) -> ExtractedMode:
    q = c.quality
    return ExtractedMode(c.frequency_hz, c.damping_ratio, _normalised_shape(c.residue, names), q.mpc, q.mpd_deg or 0.0,
                         q.frequency_std_hz, q.damping_std, q.n_stable_orders, q, c.verdict, c.reasons, c.found_by)


def _lscf_modes(f, frf, names, band, *, max_order, stability, confirmation, kind, window_tau_s, coherence, n_modes,
                picked, band_source, notes, n_averages=None) -> ModalExtraction:
    f_min, f_max = band
    lines_in_band = int(np.count_nonzero((f >= f_min) & (f <= f_max)))
    cap = max_order if max_order is not None else min(AUTO_ORDERS[-1], 2 * ((2 * lines_in_band - 1) // 4))
    if cap < 2:
        raise ModalExtractError(f"{lines_in_band} lines in [{f_min:g}, {f_max:g}] Hz are too few for LSCF")
    estimator = LscfEstimator(f, frf, f_min=f_min, f_max=f_max, max_order=cap, window_tau_s=window_tau_s)
    if max_order is None:
        step, grow_notes, converged = _grow(f, frf, estimator, stability, confirmation, kind, coherence, n_modes, picked, n_averages)
    else:
        step, grow_notes, converged = _step(f, frf, estimator, estimator.max_order, stability, confirmation, kind, coherence,
                                            n_modes, picked, n_averages), [], None
    if estimator.order_limit_reason:
        grow_notes.append(estimator.order_limit_reason)
    diagram = step.diagram
    # Once the order is settled: peaks its modes leave unexplained, searched on local diagrams.
    found = search_unexplained_peaks(f, frf, diagram, step.confirmation, kind=kind, criteria=confirmation, coherence=coherence,
                                     n_averages=n_averages, n_modes=n_modes)
    warnings = list(notes) + list(diagram.warnings) + list(found.notes) + grow_notes
    modes = tuple(_as_mode(m, names) for m in found.modes)
    candidates = tuple(_as_mode(c, names) for c in found.candidates)
    if found.promising:
        warnings.append(f"the data confirm the columns at {hz_list(found.promising)}, but the diagram does not call them stable: "
                        "listed as candidates; pick them to keep them")
    searched = sorted(c.frequency_hz for c in found.candidates if c.found_by == "peak search")
    rejected = [c for c in candidates if c.verdict in ("rejected", "merged") and c.found_by == "diagram"]
    if searched:
        warnings.append(f"the peak search found no mode the data confirm at {hz_list(searched)} (columns of local diagrams "
                        "at peaks the modes did not explain): listed as candidates with their reasons")
    if rejected:
        warnings.append(f"{len(rejected)} stable column(s) not confirmed by the data as modes ({hz_list([c.frequency_hz for c in rejected])}): "
                        "listed as candidates with their reasons")
    found_here = [m.frequency_hz for m in found.modes if m.found_by == "peak search"]
    if found_here:
        warnings.append(f"{hz_list(found_here)}: found by the peak search (a clear, coherent peak the diagram's modes did not explain, "
                        "a column of a local diagram there that the data confirm); their reasons say how")
    damped = diagram.damped_warning([m.frequency_hz for m in modes])
    if damped:
        warnings.append(damped)
    if not modes:
        warnings += _out_of_band(f, frf, f_min, f_max)
        if not warnings:
            warnings.append("no mode identified in the band")
    one_channel = frf.shape[0] < 2
    auto_mac = np.zeros((0, 0)) if one_channel or found.fit is None else mac(found.fit.residues, found.fit.residues)
    accepted_columns = tuple(k for k, col in enumerate(diagram.columns)
                             if any(diagram.column_of(m.pole) is col for m in found.modes if m.found_by == "diagram"))
    return ModalExtraction(modes, "lscf", diagram, float(f_min), float(f_max), window_tau_s, tuple(warnings), auto_mac,
                           diagram.orders[-1].order, None if found.fit is None else found.fit.frequency_hz,
                           None if found.fit is None else found.fit.reconstruction, candidates, band_source,
                           coherence is not None, converged, accepted_columns)


def _out_of_band(f: np.ndarray, frf: np.ndarray, f_min: float, f_max: float) -> list[str]:
    """A sentence when the FRFs' strongest resonance lies outside the band, or rises to its edge."""
    power = np.sum(np.abs(frf) ** 2, axis=0)
    finite = np.isfinite(power) & (f > 0)
    inside = finite & (f >= f_min) & (f <= f_max)
    if not inside.any():
        return []
    k_in = np.flatnonzero(inside)[int(np.argmax(power[inside]))]
    peak_all = np.flatnonzero(finite)[int(np.argmax(power[finite]))]
    notes = []
    if not inside[peak_all] and power[peak_all] > 2 * power[k_in]:
        notes.append(f"the FRFs' strongest resonance is at {f[peak_all]:.4g} Hz, outside the band "
                     f"[{f_min:g}, {f_max:g}] Hz; widen the band to identify it")
    elif k_in in (np.flatnonzero(inside)[0], np.flatnonzero(inside)[-1]):
        notes.append(f"the FRF magnitude is largest at the band edge ({f[k_in]:.4g} Hz): a resonance may lie "
                     f"outside [{f_min:g}, {f_max:g}] Hz")
    return notes


def _band(f: np.ndarray, frf: np.ndarray, coherence: np.ndarray | None, f_min: float | None, f_max: float | None,
          min_coherence: float) -> tuple[float, float, str]:
    """(f_min, f_max, where they came from): each end the user gave, the other from the data
    (:func:`default_band`)."""
    if f_min is not None and f_max is not None:
        return f_min, f_max, "given"
    lo, hi, source = default_band(f, frf, coherence, min_coherence=min_coherence)
    return (lo if f_min is None else f_min), (hi if f_max is None else f_max), source


def extract_modes(
    frequency_hz: np.ndarray,
    H: np.ndarray,
    *,
    f_min: float | None = None,
    f_max: float | None = None,
    max_order: int | None = None,
    method: Literal["lscf", "peak"] = "lscf",
    n_modes: int | None = None,
    channel_names: Sequence[str] | None = None,
    window_tau_s: float | None = None,
    stability: StabilityCriteria | None = None,
    confirmation: ConfirmationCriteria | None = None,
    frf_kind: FrfKind = "accelerance",
    min_prominence_db: float = 6.0,
    poles: np.ndarray | None = None,
    coherence: np.ndarray | None = None,
    n_averages: int | None = None,
) -> ModalExtraction:
    """Identify the modes in ``[f_min, f_max]`` from an FRF matrix.

    Parameters
    ----------
    frequency_hz : array_like
        Shape ``(n_f,)``, Hz, uniformly spaced.
    H : array_like
        Complex FRFs, shape ``(n_out, n_in, n_f)``, ``(n_frf, n_f)`` or ``(n_f,)``.
    f_min, f_max : float, optional
        Analysis band, Hz; each one not given comes from the data (:func:`default_band`).
    max_order : int, optional
        Highest LSCF denominator degree (even orders from 2 are evaluated); default: grown until
        the accepted modes are stable (module docstring). Ignored by ``"peak"``.
    method : {'lscf', 'peak'}
    n_modes : int, optional
        Report at most this many modes (those that explain the most / the most prominent peaks).
    channel_names : sequence of str, optional
        One per FRF (``n_out * n_in`` of them, output-major); default ``out1__in1``-style names
        for 3-D input and ``frf1, ...`` otherwise.
    window_tau_s : float, optional
        Exponential window time constant of the data (s), to correct the damping.
    stability : StabilityCriteria, optional
        Stabilisation thresholds of the diagram.
    confirmation : ConfirmationCriteria, optional
        What the data must show for a stable column to be a mode.
    frf_kind : {'receptance', 'mobility', 'accelerance'}
        Form of the FRFs, for the LSFD residual terms. Default accelerance (accelerometer data).
    min_prominence_db : float
        Peak-picking threshold.
    poles : array_like, optional
        Complex, shape ``(n_modes,)``, rad/s, upper half plane, window-corrected (as the diagram
        shows them; :func:`pole_from_frequency_damping` builds them from Hz and damping ratios):
        the modes, instead of the automatic selection (LSCF only).
    coherence : array_like, optional
        Shape ``(n_frf, n_f)`` or ``(n_f,)``: each FRF's (multiple) coherence, for the default band
        and the modes' coherence test.
    n_averages : int, optional
        Averages behind the FRFs: with one (or coherence exactly 1 everywhere) the coherence says
        nothing and is not used, which the warnings say.

    Returns
    -------
    ModalExtraction
    """
    f = np.asarray(frequency_hz, dtype=np.float64)
    frf, names = _frf_matrix(f, np.asarray(H, dtype=np.complex128), channel_names)
    stability = stability or StabilityCriteria()
    confirmation = confirmation or ConfirmationCriteria()
    coh, coherence_note = _informative_coherence(coherence, frf, n_averages)
    notes = [coherence_note] if coherence_note else []
    f_min, f_max, band_source = _band(f, frf, coh, f_min, f_max, confirmation.min_coherence)
    _check_arguments(f, f_min, f_max, n_modes, window_tau_s, max_order, method)
    picked = _picked_poles(poles, f_min, f_max, method)
    if method == "peak":
        return _peak_modes(f, frf, names, f_min, f_max, n_modes, min_prominence_db, frf_kind, window_tau_s)
    with single_threaded_blas():
        return _lscf_modes(f, frf, names, (f_min, f_max), max_order=max_order, stability=stability, confirmation=confirmation,
                           kind=frf_kind, window_tau_s=window_tau_s, coherence=coh, n_modes=n_modes, picked=picked,
                           band_source=band_source, notes=notes, n_averages=n_averages)


def _peak_modes(f, frf, names, f_min, f_max, n_modes, min_prominence_db, frf_kind, window_tau_s) -> ModalExtraction:
    modes = []
    for peak in pick_peaks(f, frf, f_min=f_min, f_max=f_max, n_modes=n_modes, min_prominence_db=min_prominence_db):
        zeta, fn = peak.damping_ratio, peak.frequency_hz
        if np.isfinite(zeta) and 2 * zeta**2 < 1:
            # The magnitude peak is not at the natural frequency but at w_n*sqrt(1 - 2 zeta^2)
            # for receptance, w_n for mobility and w_n/sqrt(1 - 2 zeta^2) for accelerance.
            shift = np.sqrt(1 - 2 * zeta**2)
            fn = {"receptance": fn / shift, "mobility": fn, "accelerance": fn * shift}[frf_kind]
        if window_tau_s is not None and np.isfinite(zeta):
            s = remove_exponential_window(pole_from_frequency_damping(fn, zeta)[None], window_tau_s)
            fn_arr, z_arr = pole_frequency_damping(s)
            fn, zeta = float(fn_arr[0]), float(z_arr[0])
        modes.append(ExtractedMode(fn, zeta, _normalised_shape(peak.shape, names), mpc(peak.shape), mpd(peak.shape),
                                   verdict="peak", found_by="peak"))
    warnings = []
    if not modes:
        warnings = _out_of_band(f, frf, f_min, f_max) + [
            f"no peak of the FRF power sum is {min_prominence_db:g} dB more prominent than its surroundings in the band; "
            "lower min_prominence_db or use lscf"]
    shapes = np.array([[m.shape[n] for n in names] for m in modes]).T if modes else np.zeros((len(names), 0))
    auto_mac = mac(shapes, shapes) if modes and len(names) > 1 else np.zeros((0, 0))
    return ModalExtraction(tuple(modes), "peak", None, float(f_min), float(f_max), window_tau_s, tuple(warnings), auto_mac)
