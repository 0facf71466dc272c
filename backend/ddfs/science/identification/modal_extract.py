"""Modal parameters (frequency, damping, shape, MPC, MPD) from measured FRFs: the ``modal_extract`` entry point.

Two methods: ``"lscf"`` (default; :mod:`ddfs.science.identification.lscf` for the poles over model
orders, :mod:`ddfs.science.identification.pole_selection` for the stabilisation diagram and the
selection, LSFD for the shapes) and ``"peak"`` (:mod:`ddfs.science.identification.peak_picking`:
half-power damping). The paper's modal test (section 3.2, Tables 3-4) reports natural frequencies
from hammer FRFs; this is where they come from.

Model order. Without ``max_order`` the diagram grows (orders 32, 48, 64, 96, 128, 160, up to what
the band's lines and the normal equations carry) until the selected set stops changing between
two steps (same modes, frequencies within ``frequency_tol``, damping within twice ``damping_tol``);
modes whose own term in the LSFD model is lost in its misfit are dropped at each step (noise
poles, which high orders make stable; ``min_contribution``): a wide band at fine resolution needs more poles than a narrow one, and a fixed order
missed clear modes there. With ``max_order`` the diagram is built to that order only.

Poles picked by the user (``poles``) replace the automatic selection: LSFD runs on exactly those,
and the diagram is still built so the picks can be checked against it.

Shapes are reported per FRF channel, normalised so that the largest component is ``1 + 0j``
(relative amplitudes and phases; the absolute scale needs a driving point and is not reported).
For one input the channel is the output name; for several inputs it is ``"<out>__<in>"``.
Damping from exponentially windowed data is corrected when ``window_tau_s`` is given (the pole
moves by ``+1 / tau``, see :func:`ddfs.science.identification.lscf.remove_exponential_window`).

Every result that reports fewer modes than the data seem to hold says why in ``warnings``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Sequence

import numpy as np

from ddfs.science.dynamics.mac import mac
from ddfs.science.errors import InvalidInput
from ddfs.science.identification.lscf import (
    FRF_POWER,
    FrfKind,
    LscfEstimator,
    LsfdFit,
    lsfd,
    pole_frequency_damping,
    remove_exponential_window,
)
from ddfs.science.identification.mode_indicators import mpc, mpd
from ddfs.science.identification.peak_picking import pick_peaks
from ddfs.science.identification.pole_selection import StabilisationDiagram, StabilityCriteria, stabilisation_diagram

# Orders the automatic diagram grows through; it stops at the first step whose selection equals
# the previous step's. 32 carries 16 modes, enough for most bands; 160 is the ceiling.
AUTO_ORDERS = (32, 48, 64, 96, 128, 160)


class ModalExtractError(InvalidInput):
    """Invalid arguments for modal extraction."""


@dataclass(frozen=True)
class ExtractedMode:
    """One identified mode.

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
        Mean phase deviation of the shape, degrees (0 for a real mode).
    frequency_std_hz, damping_std : float or None
        Spread (standard deviation) over the stable orders of the mode's column; None when the
        mode has no column (peak picking, or a picked pole off every column).
    n_stable_orders : int
        Orders at which the mode's column is fully stable (0 without a column).
    """

    frequency_hz: float
    damping_ratio: float
    shape: dict[str, complex]
    mpc: float
    mpd: float = 0.0
    frequency_std_hz: float | None = None
    damping_std: float | None = None
    n_stable_orders: int = 0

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
        }


@dataclass(frozen=True)
class ModalExtraction:
    """Result of :func:`extract_modes`.

    Attributes
    ----------
    modes : tuple of ExtractedMode
        By ascending frequency.
    method : str
        ``"lscf"`` or ``"peak"``.
    stabilisation : StabilisationDiagram or None
        The LSCF diagram (None for peak picking).
    f_min_hz, f_max_hz : float
    window_tau_s : float or None
    warnings : tuple of str
        Why modes the data seem to hold were not reported, limits met; empty when all is clear.
    auto_mac : numpy.ndarray
        Shape ``(n_modes, n_modes)``: MAC between the modes' shapes (1 on the diagonal); a large
        off-diagonal value flags two poles describing one mode, or a spurious pole.
    max_order : int or None
        Highest model order of the diagram (LSCF).
    fit_frequency_hz, fit_frf : numpy.ndarray or None
        The LSFD fit over the band (LSCF only): frequency lines (Hz) and the modal model's FRFs,
        shape ``(n_frf, n_band)``, to draw over the measured ones.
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

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def damping_ratios(self) -> np.ndarray:
        return np.array([m.damping_ratio for m in self.modes])

    def to_dict(self) -> dict[str, Any]:
        if self.stabilisation is not None:
            stabilisation = self.stabilisation.to_dict()
        else:
            stabilisation = {
                "method": self.method,
                "f_min_hz": self.f_min_hz,
                "f_max_hz": self.f_max_hz,
                "window_tau_s": self.window_tau_s,
                "orders": [],
                "columns": [],
                "selected": [
                    {"order": None, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio}
                    for m in self.modes
                ],
                "selection": "peaks",
                "warnings": list(self.warnings),
            }
        return {
            "modes": [m.to_dict() for m in self.modes],
            "stabilisation": stabilisation,
            "warnings": list(self.warnings),
            "auto_mac": self.auto_mac.tolist(),
            "max_order": self.max_order,
        }


def _normalised_shape(vector: np.ndarray, names: Sequence[str]) -> dict[str, complex]:
    k = int(np.argmax(np.abs(vector)))
    unit = vector / vector[k] if vector[k] != 0 else vector
    return {name: complex(v) for name, v in zip(names, unit)}


def pole_from_frequency_damping(frequency_hz, damping_ratio) -> np.ndarray:
    """Continuous-time poles ``-zeta w + j w sqrt(1 - zeta^2)`` (rad/s) of natural frequencies (Hz)."""
    w = 2 * np.pi * np.asarray(frequency_hz, dtype=np.float64)
    z = np.asarray(damping_ratio, dtype=np.float64)
    return -z * w + 1j * w * np.sqrt(1 - z**2)


def _same_selection(a: np.ndarray, b: np.ndarray, criteria: StabilityCriteria) -> bool:
    """Two sets of selected poles agree: as many, frequencies within ``frequency_tol``, damping
    ratios within twice ``damping_tol`` (a weak mode's damping creeps down with the order, step
    after step, until the model carries it; between consecutive orders it stays within tolerance)."""
    if a.shape != b.shape:
        return False
    a, b = a[np.argsort(np.abs(a))], b[np.argsort(np.abs(b))]
    fa, za = pole_frequency_damping(a)
    fb, zb = pole_frequency_damping(b)
    return bool(np.all(np.abs(fa - fb) <= criteria.frequency_tol * np.minimum(fa, fb))
                and np.all(np.abs(za - zb) <= 2 * criteria.damping_tol * np.minimum(za, zb)))


@dataclass(frozen=True)
class _Selection:
    """The modes of one diagram after the contribution test, with their LSFD fit."""

    diagram: StabilisationDiagram
    poles: np.ndarray  # window-corrected, rad/s
    fit: LsfdFit | None
    notes: tuple[str, ...]


def _fit_selection(f, frf, diagram: StabilisationDiagram, kind: FrfKind, window_tau_s: float | None) -> _Selection:
    """LSFD on the diagram's modes; automatic ones whose term is lost in the misfit are dropped."""
    corrected = diagram.selected_poles()
    shift = 1.0 / window_tau_s if window_tau_s is not None else 0.0
    if not corrected.size:
        return _Selection(diagram, corrected, None, ())
    # LSFD fits the data as measured: with the window's pole shift put back.
    fit = lsfd(f, frf, corrected - shift, f_min=diagram.f_min_hz, f_max=diagram.f_max_hz, kind=kind)
    if diagram.picked is not None or diagram.criteria.min_contribution == 0:
        return _Selection(diagram, corrected, fit, ())
    ratio = modal_contribution(f, frf, fit, corrected - shift, kind)
    keep = ratio >= diagram.criteria.min_contribution
    if keep.all():
        return _Selection(diagram, corrected, fit, ())
    fn, _ = pole_frequency_damping(corrected[~keep])
    note = (f"stable columns at {', '.join(f'{v:.4g}' for v in fn)} Hz were dropped: their term in the modal model peaks at "
            f"{', '.join(f'{v:.2g}' for v in ratio[~keep])} times the model's median misfit, below min_contribution = "
            f"{diagram.criteria.min_contribution:g} (poles fitted to noise); lower it or pick poles to keep them")
    kept = corrected[keep]
    fit = lsfd(f, frf, kept - shift, f_min=diagram.f_min_hz, f_max=diagram.f_max_hz, kind=kind) if kept.size else None
    return _Selection(diagram, kept, fit, (note,))


def modal_contribution(f, frf, fit: LsfdFit, poles: np.ndarray, kind: FrfKind) -> np.ndarray:
    """Peak over the band of each mode's own LSFD term, in units of the model's median misfit.

    Both are 2-norms over the FRFs at each line: ``max_w ||C_r(w)|| / median_w ||H(w) - H_fit(w)||``
    with ``C_r = (jw)^p (A_r / (jw - s_r) + A_r* / (jw - s_r*))``. Shape ``(n_modes,)``.
    """
    band = (f >= fit.frequency_hz[0]) & (f <= fit.frequency_hz[-1]) & np.all(np.isfinite(frf), axis=0)
    misfit = float(np.median(np.linalg.norm(frf[:, band] - fit.reconstruction, axis=0)))
    jw = 2j * np.pi * fit.frequency_hz
    factor = jw ** FRF_POWER[kind]
    peaks = np.empty(poles.shape[0])
    for r, s in enumerate(poles):
        A = fit.residues[:, r][:, None]
        term = factor[None, :] * (A / (jw - s) + np.conj(A) / (jw - np.conj(s)))
        peaks[r] = np.linalg.norm(term, axis=0).max()
    return peaks / misfit if misfit > 0 else np.full(poles.shape[0], np.inf)


def _auto_selection(f, frf, estimator: LscfEstimator, criteria: StabilityCriteria, common: dict[str, Any],
                    kind: FrfKind) -> tuple[_Selection, list[str]]:
    """Grow the diagram through AUTO_ORDERS until the selected modes stop changing."""
    steps = sorted(set([n for n in AUTO_ORDERS if n < estimator.max_order] + [min(AUTO_ORDERS[-1], estimator.max_order)]))
    notes: list[str] = []
    selection = previous = None
    for n in steps:
        diagram = stabilisation_diagram(estimator.orders(2, n), criteria=criteria, **common)
        selection = _fit_selection(f, frf, diagram, kind, common["window_tau_s"])
        if previous is not None and _same_selection(selection.poles, previous.poles, criteria):
            return selection, notes
        previous = selection
    if len(steps) > 1:
        notes.append(f"the selection still changed at the highest order tried ({steps[-1]}); check the diagram "
                     "or set max_order")
    if estimator.order_limit_reason:
        notes.append(estimator.order_limit_reason)
    return selection, notes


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


def extract_modes(
    frequency_hz: np.ndarray,
    H: np.ndarray,
    *,
    f_min: float,
    f_max: float,
    max_order: int | None = None,
    method: Literal["lscf", "peak"] = "lscf",
    n_modes: int | None = None,
    channel_names: Sequence[str] | None = None,
    window_tau_s: float | None = None,
    stability: StabilityCriteria | None = None,
    frf_kind: FrfKind = "accelerance",
    min_prominence_db: float = 6.0,
    poles: np.ndarray | None = None,
) -> ModalExtraction:
    """Identify the modes in ``[f_min, f_max]`` from an FRF matrix.

    Parameters
    ----------
    frequency_hz : array_like
        Shape ``(n_f,)``, Hz, uniformly spaced.
    H : array_like
        Complex FRFs, shape ``(n_out, n_in, n_f)``, ``(n_frf, n_f)`` or ``(n_f,)``.
    f_min, f_max : float
        Analysis band, Hz.
    max_order : int, optional
        Highest LSCF denominator degree (even orders from 2 are evaluated); default: grown until
        the selection is stable (module docstring). Ignored by ``"peak"``.
    method : {'lscf', 'peak'}
    n_modes : int, optional
        Number of modes to report (the most stable columns / most prominent peaks).
    channel_names : sequence of str, optional
        One per FRF (``n_out * n_in`` of them, output-major); default ``out1__in1``-style names
        for 3-D input and ``frf1, ...`` otherwise.
    window_tau_s : float, optional
        Exponential window time constant of the data (s), to correct the damping.
    stability : StabilityCriteria, optional
        Stabilisation and selection thresholds.
    frf_kind : {'receptance', 'mobility', 'accelerance'}
        Form of the FRFs, for the LSFD residual terms. Default accelerance (accelerometer data).
    min_prominence_db : float
        Peak-picking threshold.
    poles : array_like, optional
        Complex, shape ``(n_modes,)``, rad/s, upper half plane, window-corrected (as the diagram
        shows them; :func:`pole_from_frequency_damping` builds them from Hz and damping ratios):
        the modes, instead of the automatic selection (LSCF only).

    Returns
    -------
    ModalExtraction
    """
    f = np.asarray(frequency_hz, dtype=np.float64)
    Ha = np.asarray(H, dtype=np.complex128)
    if f.ndim != 1:
        raise ModalExtractError(f"frequency_hz must be 1-D, got shape {f.shape}")
    if Ha.shape[-1] != f.shape[0]:
        raise ModalExtractError(f"H has {Ha.shape[-1]} lines, frequency_hz has {f.shape[0]}")
    if Ha.ndim == 3:
        default_names = [f"out{o + 1}" if Ha.shape[1] == 1 else f"out{o + 1}__in{i + 1}" for o in range(Ha.shape[0]) for i in range(Ha.shape[1])]
        frf = Ha.reshape(-1, f.shape[0])
    elif Ha.ndim in (1, 2):
        frf = np.atleast_2d(Ha)
        default_names = [f"frf{k + 1}" for k in range(frf.shape[0])]
    else:
        raise ModalExtractError(f"H must be 1-, 2- or 3-D, got shape {Ha.shape}")
    names = list(channel_names) if channel_names is not None else default_names
    if len(names) != frf.shape[0] or len(set(names)) != len(names):
        raise ModalExtractError(f"need {frf.shape[0]} unique channel names, got {names}")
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
    picked = None
    if poles is not None:
        picked = np.atleast_1d(np.asarray(poles, dtype=np.complex128))
        picked = picked[np.argsort(np.abs(picked))]  # by natural frequency
        fp, zp = pole_frequency_damping(picked)
        if picked.size == 0 or np.any(picked.imag <= 0) or np.any(zp <= 0) or np.any((fp < f_min) | (fp > f_max)):
            raise ModalExtractError(
                f"picked poles must be stable, in the upper half plane and inside [{f_min:g}, {f_max:g}] Hz; got "
                + ", ".join(f"{a:.4g} Hz / {b:.3g}" for a, b in zip(fp, zp)))
        if method != "lscf":
            raise ModalExtractError("picked poles need method 'lscf' (LSFD on the given poles)")

    if method == "peak":
        return _peak_modes(f, frf, names, f_min, f_max, n_modes, min_prominence_db, frf_kind, window_tau_s)
    if method != "lscf":
        raise ModalExtractError(f"method must be 'lscf' or 'peak', got {method!r}")

    criteria = stability or StabilityCriteria()
    lines_in_band = int(np.count_nonzero((f >= f_min) & (f <= f_max)))
    cap = max_order if max_order is not None else min(AUTO_ORDERS[-1], 2 * ((2 * lines_in_band - 1) // 4))
    if cap < 2:
        raise ModalExtractError(f"{lines_in_band} lines in [{f_min:g}, {f_max:g}] Hz are too few for LSCF")
    estimator = LscfEstimator(f, frf, f_min=f_min, f_max=f_max, max_order=cap, window_tau_s=window_tau_s)
    common = dict(f_min=f_min, f_max=f_max, n_modes=n_modes, window_tau_s=window_tau_s, picked=picked)
    if max_order is None:
        selection, notes = _auto_selection(f, frf, estimator, criteria, common, frf_kind)
    else:
        diagram = stabilisation_diagram(estimator.orders(), criteria=criteria, **common)
        selection = _fit_selection(f, frf, diagram, frf_kind, window_tau_s)
        notes = [estimator.order_limit_reason] if estimator.order_limit_reason else []
    diagram, corrected, fit = selection.diagram, selection.poles, selection.fit
    warnings = list(diagram.warnings) + list(selection.notes) + notes
    modes = []
    auto_mac = np.zeros((0, 0))
    if corrected.size:
        fn, zeta = pole_frequency_damping(corrected)
        for r in range(corrected.shape[0]):
            shape = fit.residues[:, r]
            column = diagram.column_of(corrected[r])
            modes.append(ExtractedMode(
                float(fn[r]), float(zeta[r]), _normalised_shape(shape, names), mpc(shape), mpd(shape),
                column.frequency_std_hz if column is not None else None,
                column.damping_std if column is not None else None,
                column.n_full_orders if column is not None else 0,
            ))
        auto_mac = mac(fit.residues, fit.residues)
    else:
        warnings += _out_of_band(f, frf, f_min, f_max)
        if not warnings:
            warnings.append("no mode identified in the band")
    return ModalExtraction(tuple(modes), "lscf", diagram, float(f_min), float(f_max), window_tau_s, tuple(warnings),
                           auto_mac, diagram.orders[-1].order,
                           fit.frequency_hz if fit is not None else None, fit.reconstruction if fit is not None else None)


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
        modes.append(ExtractedMode(fn, zeta, _normalised_shape(peak.shape, names), mpc(peak.shape), mpd(peak.shape)))
    warnings = []
    if not modes:
        warnings = _out_of_band(f, frf, f_min, f_max) + [
            f"no peak of the FRF power sum is {min_prominence_db:g} dB more prominent than its surroundings in the band; "
            "lower min_prominence_db or use lscf"]
    shapes = np.array([[m.shape[n] for n in names] for m in modes]).T if modes else np.zeros((len(names), 0))
    return ModalExtraction(tuple(modes), "peak", None, float(f_min), float(f_max), window_tau_s, tuple(warnings),
                           mac(shapes, shapes) if modes else np.zeros((0, 0)))
