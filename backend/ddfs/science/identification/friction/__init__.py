"""Friction identification of the feed axes from constant-velocity runs (paper eq. 20, Fig. 7,
Table 1).

The pipeline a test-bench engineer follows:

1. runs that log position only -> :func:`velocity_from_position` (local polynomial derivative);
2. raw constant-velocity runs -> :func:`extract_plateaus` (one steady-state ``(v, F)`` point per run);
3. steady-state points of one axis -> :func:`fit_friction`; of both axes, stacked with an ``axis``
   channel (1.0 = y1, 2.0 = y2) -> :func:`fit_friction_axes`.

The model and its analytic Jacobian live in :mod:`ddfs.science.friction_model` (signed force
``F(v) = sign(v) [F_C + (F_S - F_C) exp(-|v/v_s|^delta)] + F_v v``; see there for how the viscous
term combines with ``sign(v)``). Because ``F`` is odd, a symmetric fit is a fit of the magnitude
``g(|v|)`` to ``sign(v) F``: the residuals are identical up to sign.

Uncertainty. With ``loss="linear"`` the covariance is the classical ``s^2 (J^T J)^-1`` (as
``scipy.optimize.curve_fit``). With a robust loss, ``s^2 (J^T J)^-1`` would be wrong (it ignores the
down-weighting), so the M-estimator sandwich ``A^-1 B A^-1`` is used, ``A = J^T diag(psi') J``,
``B = n/(n-p) J^T diag(psi^2) J``, ``psi`` the loss's influence function. Both assume independent
residuals: samples of one raw run are not independent, which is why fitting plateau means
(one point per run) gives the more honest intervals. Intervals use Student's t with ``n - p``
degrees of freedom; ``v_s`` is fitted as ``ln v_s`` so its interval is asymmetric and positive.
A parameter the data cannot determine gets a non-finite standard error (``None`` in ``to_dict``)
and a warning naming the reason.

The package: :mod:`.plateaus` (raw runs -> steady-state points), :mod:`.model` (what a fit
returns), :mod:`.fit` (the least-squares fits), :mod:`.uncertainty` (losses and covariance),
:mod:`.arguments` (shared checks).
"""

from .fit import axis_masks, fit_friction, fit_friction_axes
from .model import AXIS_NAMES, FrictionAxesFit, FrictionFit
from .plateaus import Plateaus, extract_plateaus, find_constant_segments, velocity_from_position

__all__ = [
    "AXIS_NAMES",
    "FrictionAxesFit",
    "FrictionFit",
    "Plateaus",
    "axis_masks",
    "extract_plateaus",
    "find_constant_segments",
    "fit_friction",
    "fit_friction_axes",
    "velocity_from_position",
]
