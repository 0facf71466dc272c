"""Modal assurance criterion between two sets of shapes."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from ddfs.science.errors import InvalidInput

__all__ = ["FREQUENCY_WEIGHT", "COMPARISON_MAX_RATIO", "COMPARISON_MAC_FLOOR", "mac", "pair_by_mac"]

#: Weight of the frequency distance |ln(f_model / f_measured)| against the MAC in
#: :func:`pair_by_mac`. Corner sensors see the stage only: two yaw-dominated modes (the stage
#: yawing with the nuts, and the nuts twisting against it) can look alike there (MAC 0.99 both, on
#: the paper rig at X_g = L/2) while lying a decade apart. At 0.25 per e-fold, a factor 2 in
#: frequency costs 0.17 of MAC: shapes still decide between modes within tens of per cent of
#: each other, and a decade costs 0.58, more than any MAC can make up.
FREQUENCY_WEIGHT = 0.25

#: Widest frequency ratio at which the modal comparison still calls a model mode the prediction of
#: a measured one. The weight above is soft: a decoy 3.75x away with MAC 0.99 (the demo's corner
#: accelerometers at Z_g = 300 mm, X_g = 400 mm, where the extraction found 3 of 4 modes) still
#: outscored the model mode 8 % away. A model that misses a mode by a factor 2 has not predicted it;
#: such a measured mode pairs within the window or is reported unpaired. Model updating pairs
#: inside the window first too, but keeps every measured mode paired: a mode that could leave
#: the cost would let the optimiser gain by pushing modes away.
COMPARISON_MAX_RATIO = 2.0

#: Least MAC at which the modal comparison calls a model mode the prediction of a measured one,
#: where shapes exist. MAC is the squared cosine of the angle between the two shapes at the
#: sensors: at 0.5 (45 degrees) as much of the measured shape lies across the model shape as
#: along it, so below it the model mode describes less of what was measured than it leaves out,
#: and the pair is a coincidence of frequency, not the same mode. The floor is set low on
#: purpose: the comparison exists to show a wrong model's errors, and a model that is wrong in
#: shape as well as in frequency must still pair. On the demo's built machine (a workpiece
#: inertia the 5-DOF model cannot follow) the true pairs reach down to MAC 0.58 (the low-order
#: torsion at Z_g = 300 mm, X_g = 400 mm; 0.81-1.0 elsewhere). The 2-DOF model's axial mode, which
#: has no coupling to the yaw, scores 0.42 and 0.02 against the coupled axial-and-torsion mode the
#: bench shows at X_g = 400 mm: it does not describe that mode, and is left unpaired there. A
#: decoy of another mode's shape scored 0.001 (Z_g = 300 mm, X_g = 400 mm, before the frequency
#: window). The floor is far above the MAC two unrelated shapes on n sensors have on average (1/n:
#: 0.11 for the nine corner directions of a bench) and below the 0.8-0.9 that test-analysis
#: correlation asks of a model already taken as good (Allemang 2003, "The modal assurance
#: criterion, twenty years of use and abuse"), which would call the modes of a model still under
#: test unpaired. Model updating applies no floor: its residual needs every measured mode.
COMPARISON_MAC_FLOOR = 0.5


def mac(phi_a, phi_b) -> np.ndarray:
    """MAC matrix between two sets of mode shapes.

    MAC_ij = |phi_a,i^H phi_b,j|^2 / ((phi_a,i^H phi_a,i) (phi_b,j^H phi_b,j)): 1 for
    collinear shapes, 0 for orthogonal ones. Complex shapes are allowed.

    Parameters
    ----------
    phi_a : array_like
        Shape ``(n_points,)`` or ``(n_points, n_a)``: shapes as columns.
    phi_b : array_like
        Shape ``(n_points,)`` or ``(n_points, n_b)``, on the same points in the same order.
        Leading batch dimensions ``(*batch, n_points, n)`` broadcast.

    Returns
    -------
    numpy.ndarray
        Shape ``(*batch, n_a, n_b)``, real, in [0, 1]; a zero shape gives MAC 0.
    """
    a = np.asarray(phi_a)
    b = np.asarray(phi_b)
    if a.ndim == 1:
        a = a[:, None]
    if b.ndim == 1:
        b = b[:, None]
    if a.shape[-2] != b.shape[-2]:
        raise InvalidInput(f"phi_a and phi_b must have the same number of points (rows), got {a.shape[-2]} and {b.shape[-2]}")
    cross = np.abs(np.swapaxes(a.conj(), -1, -2) @ b) ** 2
    na = np.sum(np.abs(a) ** 2, axis=-2)
    nb = np.sum(np.abs(b) ** 2, axis=-2)
    denom = na[..., :, None] * nb[..., None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(denom > 0, cross / np.where(denom > 0, denom, 1.0), 0.0)
    return np.clip(out, 0.0, 1.0)


def pair_by_mac(S, f_measured, f_model, *, frequency_weight: float = FREQUENCY_WEIGHT,
                max_ratio: float | None = None, min_mac: float | None = None,
                drop_outside: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one pairing of measured with model modes: the assignment with the largest summed
    ``MAC - frequency_weight |ln(f_model / f_measured)|`` (model updating and the modal comparison
    pair the same way).

    Parameters
    ----------
    S : array_like
        MAC matrix, shape ``(n_measured, n_model)``.
    f_measured, f_model : array_like, Hz
        Shapes ``(n_measured,)`` and ``(n_model,)``, all > 0.
    max_ratio : float, optional
        Pair modes whose frequencies differ by at most this factor (e.g.
        :data:`COMPARISON_MAX_RATIO`) before any pair outside it. None: no window.
    min_mac : float, optional
        Pair modes whose MAC reaches this (e.g. :data:`COMPARISON_MAC_FLOOR`) before any pair
        below it; a pair below it is outside the window as one too far in frequency is. None: no floor.
    drop_outside : bool
        With ``max_ratio`` or ``min_mac``: leave a measured mode with no partner inside the window
        out of the returned pairs (the comparison reports it unpaired). False: pair it all the
        same (model updating, whose residual needs every measured mode).

    Returns
    -------
    rows, cols : numpy.ndarray
        Paired indices, as :func:`scipy.optimize.linear_sum_assignment` gives them (less the
        pairs outside ``max_ratio``).
    """
    distance = np.abs(np.log(np.asarray(f_model, dtype=float)[None, :] / np.asarray(f_measured, dtype=float)[:, None]))
    score = np.asarray(S, dtype=float) - frequency_weight * distance
    if max_ratio is None and min_mac is None:
        return linear_sum_assignment(-score)
    allowed = np.ones(score.shape, dtype=bool)
    if max_ratio is not None:
        allowed &= distance <= np.log(max_ratio)
    if min_mac is not None:
        allowed &= np.asarray(S, dtype=float) >= min_mac
    # Pairs outside the window cost more than any set of allowed ones can, then are dropped.
    rows, cols = linear_sum_assignment(-np.where(allowed, score, score - 1e3 * (1 + score.size)))
    if not drop_outside:
        return rows, cols
    keep = allowed[rows, cols]
    return rows[keep], cols[keep]
