"""Modal parameters (frequency, damping, shape, MPC) from measured FRFs: the ``modal_extract`` entry point.

Two methods: ``"lscf"`` (default; :mod:`ddfs.science.identification.lscf`: poles over model orders,
stabilisation diagram, automatic selection, LSFD shapes) and ``"peak"``
(:mod:`ddfs.science.identification.peak_picking`: half-power damping). The paper's modal test
(section 3.2, Tables 3-4) reports natural frequencies from hammer FRFs; this is where they come from.

Shapes are reported per FRF channel, normalised so that the largest component is ``1 + 0j``
(relative amplitudes and phases; the absolute scale needs a driving point and is not reported).
For one input the channel is the output name; for several inputs it is ``"<out>__<in>"``.
Damping from exponentially windowed data is corrected when ``window_tau_s`` is given (the pole
moves by ``+1 / tau``, see :func:`ddfs.science.identification.lscf.remove_exponential_window`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Sequence

import numpy as np

from ddfs.science.identification.lscf import (
    FrfKind,
    StabilisationDiagram,
    StabilityCriteria,
    lscf_orders,
    lsfd,
    mpc,
    pole_frequency_damping,
    remove_exponential_window,
    stabilisation_diagram,
)
from ddfs.science.identification.peak_picking import pick_peaks


class ModalExtractError(ValueError):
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
    """

    frequency_hz: float
    damping_ratio: float
    shape: dict[str, complex]
    mpc: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "frequency_hz": float(self.frequency_hz),
            "damping_ratio": float(self.damping_ratio),
            "shape": {k: [float(v.real), float(v.imag)] for k, v in self.shape.items()},
            "mpc": float(self.mpc),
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
    """

    modes: tuple[ExtractedMode, ...]
    method: str
    stabilisation: StabilisationDiagram | None
    f_min_hz: float
    f_max_hz: float
    window_tau_s: float | None
    # The LSFD fit over the band (LSCF only): frequency lines (Hz) and the modal model's FRFs,
    # shape (n_frf, n_band), to draw over the measured ones.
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
                "selected": [
                    {"order": None, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio}
                    for m in self.modes
                ],
            }
        return {"modes": [m.to_dict() for m in self.modes], "stabilisation": stabilisation}


def _normalised_shape(vector: np.ndarray, names: Sequence[str]) -> dict[str, complex]:
    k = int(np.argmax(np.abs(vector)))
    unit = vector / vector[k] if vector[k] != 0 else vector
    return {name: complex(v) for name, v in zip(names, unit)}


def extract_modes(
    frequency_hz: np.ndarray,
    H: np.ndarray,
    *,
    f_min: float,
    f_max: float,
    max_order: int = 40,
    method: Literal["lscf", "peak"] = "lscf",
    n_modes: int | None = None,
    channel_names: Sequence[str] | None = None,
    window_tau_s: float | None = None,
    stability: StabilityCriteria | None = None,
    frf_kind: FrfKind = "accelerance",
    min_prominence_db: float = 6.0,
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
    max_order : int
        Highest LSCF denominator degree (even orders from 2 are evaluated); ignored by ``"peak"``.
    method : {'lscf', 'peak'}
    n_modes : int, optional
        Number of modes to report (the most stable clusters / most prominent peaks).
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

    if method == "peak":
        modes = []
        for peak in pick_peaks(f, frf, f_min=f_min, f_max=f_max, n_modes=n_modes, min_prominence_db=min_prominence_db):
            zeta, fn = peak.damping_ratio, peak.frequency_hz
            if np.isfinite(zeta) and 2 * zeta**2 < 1:
                # The magnitude peak is not at the natural frequency but at w_n*sqrt(1 - 2 zeta^2)
                # for receptance, w_n for mobility and w_n/sqrt(1 - 2 zeta^2) for accelerance.
                shift = np.sqrt(1 - 2 * zeta**2)
                fn = {"receptance": fn / shift, "mobility": fn, "accelerance": fn * shift}[frf_kind]
            if window_tau_s is not None and np.isfinite(zeta):
                w = 2 * np.pi * fn
                s = remove_exponential_window(np.array([-zeta * w + 1j * w * np.sqrt(max(1 - zeta**2, 0.0))]), window_tau_s)
                fn_arr, z_arr = pole_frequency_damping(s)
                fn, zeta = float(fn_arr[0]), float(z_arr[0])
            modes.append(ExtractedMode(fn, zeta, _normalised_shape(peak.shape, names), mpc(peak.shape)))
        return ModalExtraction(tuple(modes), "peak", None, float(f_min), float(f_max), window_tau_s)
    if method != "lscf":
        raise ModalExtractError(f"method must be 'lscf' or 'peak', got {method!r}")

    criteria = stability or StabilityCriteria()
    orders = lscf_orders(f, frf, f_min=f_min, f_max=f_max, max_order=max_order, window_tau_s=window_tau_s)
    diagram = stabilisation_diagram(
        orders, criteria=criteria, f_min=f_min, f_max=f_max, n_modes=n_modes, window_tau_s=window_tau_s
    )
    corrected = diagram.selected_poles()
    modes = []
    fit = None
    if corrected.size:
        # LSFD fits the data as measured: with the window's pole shift put back.
        measured = corrected - (1.0 / window_tau_s if window_tau_s is not None else 0.0)
        fit = lsfd(f, frf, measured, f_min=f_min, f_max=f_max, kind=frf_kind)
        fn, zeta = pole_frequency_damping(corrected)
        for r in range(corrected.shape[0]):
            shape = fit.residues[:, r]
            modes.append(ExtractedMode(float(fn[r]), float(zeta[r]), _normalised_shape(shape, names), mpc(shape)))
    return ModalExtraction(tuple(modes), "lscf", diagram, float(f_min), float(f_max), window_tau_s,
                           fit.frequency_hz if fit is not None else None, fit.reconstruction if fit is not None else None)
