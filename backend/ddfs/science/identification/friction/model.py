"""What a friction fit returns: eq. 20's parameters of one axis (one side when asymmetric)
with their uncertainty and warnings, and the fits of both axes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ddfs.science.friction_model import PARAMETER_NAMES, StribeckParameters, friction_force

#: Codes of the ``axis`` channel of friction and acceleration runs (CONTRIBUTING.md).
AXIS_NAMES: dict[float, str] = {1.0: "y1", 2.0: "y2"}


@dataclass(frozen=True, eq=False)
class FrictionFit:
    """Eq. 20 fitted to one axis (one direction when asymmetric).

    Attributes
    ----------
    parameters : StribeckParameters
        Fitted (and fixed) values, SI.
    stderr : dict
        Standard error per parameter name; ``nan`` for a fixed parameter, ``inf`` where the data
        cannot determine it.
    ci95 : dict
        95 % interval ``(low, high)`` per parameter (``(nan, nan)`` fixed, ``(-inf, inf)``
        undetermined).
    rmse : float, N
        Root-mean-square residual (unweighted, all points, outliers included).
    n_points : int
        Points used (zero-velocity points are excluded: eq. 20 holds for ``v != 0``).
    speed_min, speed_max : float, m/s
        Range of ``|v|`` the fit saw; the model is an extrapolation outside it.
    direction : str
        ``"both"`` (symmetric fit), ``"positive"`` or ``"negative"``.
    loss : str
        Loss of the final fit; ``f_scale`` its residual scale, N.
    fixed : tuple of str
        Parameters held at given values.
    warnings : tuple of str
        What the data do not support; read before trusting a number.
    covariance : numpy.ndarray, shape (5, 5)
        Covariance of ``(F_C, F_S, v_s, delta, F_v)`` (delta method for ``v_s``); ``nan`` rows and
        columns for fixed parameters.
    negative : FrictionFit or None
        With an asymmetric fit, the negative-velocity set (``self`` then holds the positive one).
    """

    parameters: StribeckParameters
    stderr: Mapping[str, float]
    ci95: Mapping[str, tuple[float, float]]
    rmse: float
    n_points: int
    speed_min: float
    speed_max: float
    direction: str
    loss: str
    f_scale: float
    fixed: tuple[str, ...]
    warnings: tuple[str, ...]
    covariance: np.ndarray = field(repr=False)
    negative: "FrictionFit | None" = None

    @property
    def asymmetric(self) -> bool:
        return self.negative is not None

    def force(self, velocity: Any) -> np.ndarray:
        """Signed friction force predicted at ``velocity`` (m/s) -> N; uses the negative set for
        ``v < 0`` when the fit is asymmetric."""
        v = np.asarray(velocity, dtype=np.float64)
        if self.negative is None:
            return friction_force(v, self.parameters)
        return np.where(
            v < 0.0, friction_force(v, self.negative.parameters), friction_force(v, self.parameters)
        )

    def _side_dict(self) -> dict[str, Any]:
        def number(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        out: dict[str, Any] = self.parameters.to_dict()
        out.update(
            rmse=float(self.rmse),
            stderr={k: number(self.stderr[k]) for k in PARAMETER_NAMES},
            ci95={
                k: ([float(lo), float(hi)] if np.isfinite(lo) and np.isfinite(hi) else None)
                for k, (lo, hi) in ((k, self.ci95[k]) for k in PARAMETER_NAMES)
            },
            n_points=int(self.n_points),
            speed_range=[float(self.speed_min), float(self.speed_max)],
            direction=self.direction,
            loss=self.loss,
            fixed=list(self.fixed),
            warnings=list(self.warnings),
        )
        return out

    def to_dict(self) -> dict[str, Any]:
        """``{"F_C", "F_S", "v_s", "delta", "F_v", "rmse", "stderr", "ci95", "n_points",
        "warnings", "speed_range", "direction", "loss", "fixed", "asymmetric"}``; ``stderr`` and
        ``ci95`` values are ``None`` for fixed or undetermined parameters. When asymmetric, the
        top-level keys hold the positive-velocity set and ``"negative"`` the same keys for the
        negative-velocity set (magnitudes: F_C, F_S >= 0 act against the motion)."""
        out = self._side_dict()
        out["asymmetric"] = self.asymmetric
        if self.negative is not None:
            out["negative"] = self.negative._side_dict()
        return out


@dataclass(frozen=True, eq=False)
class FrictionAxesFit:
    """Friction fits of several axes (``axes["y1"]``, ``axes["y2"]``)."""

    axes: Mapping[str, FrictionFit]

    def to_dict(self) -> dict[str, Any]:
        """``{"axes": {"y1": FrictionFit.to_dict(), "y2": ...}}``."""
        return {"axes": {name: fit.to_dict() for name, fit in self.axes.items()}}
