"""Vectorised parameter sweeps with modes tracked across the grid by MAC.

All grid points are assembled and solved at once (:func:`~.modal.solve_eigen` on the
whole batch). Sorting by frequency swaps curves wherever two modes cross or come close;
tracking instead follows each mode's *shape*: at every step the modes of a point are
matched to those of its predecessor by the permutation that maximises the summed MAC.
The MAC is taken on the mass-weighted shapes v = M^1/2 phi, so that translations (m) and
rotations (rad) are compared on the common scale of kinetic energy.

On a 2-D grid the first column is tracked along axis 0, then every row is tracked along
axis 1 from its first point, all rows at once.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..rig import RigParameters, RigValidationError, check_field_values
from .modal import classify_modes, solve_eigen
from .model import check_model, mass_matrix, model_inputs, rigid_body_vectors, spring_layout, stiffness_matrix

__all__ = ["SweepResult", "sweep", "track_modes"]


@dataclass(frozen=True)
class SweepResult:
    """Modes over a grid of one or two rig parameters.

    Attributes
    ----------
    model : str
    dofs : tuple of str
    parameters : tuple of str
        Swept field names, in grid-axis order.
    values : dict of str to numpy.ndarray
        1-D grid values per parameter (SI).
    frequencies_hz : numpy.ndarray
        Shape ``(*grid_shape, n_modes)``; column r follows tracked mode r.
    shapes : numpy.ndarray
        Shape ``(*grid_shape, n_dof, n_modes)``, mass-normalised, tracked, sign-continuous.
    names : list of str
        Name of each tracked mode at the first grid point.
    names_grid : numpy.ndarray of str
        Shape ``(*grid_shape, n_modes)``: each tracked mode's name at every point (a mode's
        character can change along a sweep, e.g. axial -> axial and torsion).
    tracking_mac_min : numpy.ndarray
        Shape (n_modes,): the smallest MAC between a tracked mode's shapes at neighbouring
        points; well below 1 means the grid is too coarse to follow that mode reliably.
    """

    model: str
    dofs: tuple[str, ...]
    parameters: tuple[str, ...]
    values: dict[str, np.ndarray]
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    names: list[str]
    names_grid: np.ndarray
    tracking_mac_min: np.ndarray

    def to_dict(self, *, include_shapes: bool = False) -> dict:
        """JSON data: grid values and one frequency array (nested lists) per tracked mode."""
        out = {
            "model": self.model,
            "dofs": list(self.dofs),
            "parameters": list(self.parameters),
            "values": {k: v.tolist() for k, v in self.values.items()},
            "modes": [
                {"index": r, "name": self.names[r],
                 "frequency_hz": self.frequencies_hz[..., r].tolist(),
                 "names": self.names_grid[..., r].tolist(),
                 "tracking_mac_min": float(self.tracking_mac_min[r])}
                for r in range(self.frequencies_hz.shape[-1])
            ],
        }
        if include_shapes:
            out["shapes"] = self.shapes.tolist()
        return out


@functools.lru_cache(maxsize=8)
def _permutations(n: int) -> np.ndarray:
    return np.array(list(itertools.permutations(range(n))), dtype=int)


def _best_permutation(macs: np.ndarray) -> np.ndarray:
    """For MAC matrices (B, n_ref, n_cur), the permutation p (B, n) maximising sum_i MAC[i, p_i].

    Fast path: MAC between two orthonormal bases of the same space is doubly stochastic, so
    when every reference mode has a MAC above 0.5 with a distinct current mode, that
    assignment is the optimum (any other one replaces an entry > 0.5 by one < 0.5 in each
    changed row). Only the remaining points go through the exhaustive search.
    """
    B, n, _ = macs.shape
    greedy = np.argmax(macs, axis=-1)
    best = np.take_along_axis(macs, greedy[..., None], axis=-1)[..., 0]
    distinct = np.all(np.sort(greedy, axis=-1) == np.arange(n), axis=-1)
    hard = ~(distinct & np.all(best > 0.5, axis=-1))
    if not np.any(hard):
        return greedy
    out = greedy.copy()
    sub = macs[hard]
    if n <= 7:
        perms = _permutations(n)
        score = sub[:, np.arange(n)[None, :], perms].sum(axis=-1)
        out[hard] = perms[np.argmax(score, axis=-1)]
    else:
        from scipy.optimize import linear_sum_assignment

        out[hard] = np.array([linear_sum_assignment(-m)[1] for m in sub])
    return out


def _step(ref_w: np.ndarray, cur_w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Match the modes of ``cur`` (B, n_dof, n) to ``ref`` by MAC; return perm, signs, matched MAC."""
    dots = np.swapaxes(ref_w, -1, -2) @ cur_w  # weighted shapes are unit vectors
    macs = dots**2
    perm = _best_permutation(macs)
    idx = np.arange(perm.shape[0])[:, None]
    matched_dot = dots[idx, np.arange(perm.shape[1])[None, :], perm]
    sign = np.where(matched_dot < 0, -1.0, 1.0)
    return perm, sign, matched_dot**2


def track_modes(weighted: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tracking permutation for a 1-D or 2-D grid of mass-weighted shapes.

    Parameters
    ----------
    weighted : numpy.ndarray
        Shape ``(*grid_shape, n_dof, n_modes)``, orthonormal columns, grid of 1 or 2 axes.

    Returns
    -------
    perm : numpy.ndarray
        Shape ``(*grid_shape, n_modes)``: tracked mode r at a point is sorted mode perm[..., r].
    sign : numpy.ndarray
        Shape ``(*grid_shape, n_modes)``: sign flips that keep each tracked shape continuous.
    mac_min : numpy.ndarray
        Shape (n_modes,).
    """
    grid = weighted.shape[:-2]
    n = weighted.shape[-1]
    perm = np.empty(grid + (n,), dtype=int)
    sign = np.ones(grid + (n,))
    mac_min = np.ones(n)

    def apply(w, p, s):
        return np.take_along_axis(w, p[..., None, :], axis=-1) * s[..., None, :]

    first = tuple([0] * len(grid))
    perm[first] = np.arange(n)
    # along axis 0 (for a 2-D grid: column 0)
    col = weighted[(slice(None),) + (0,) * (len(grid) - 1)]  # (n0, n_dof, n)
    tracked_prev = col[0][None]
    for i in range(1, grid[0]):
        p, s, m = _step(tracked_prev, col[i][None])
        idx = (i,) + (0,) * (len(grid) - 1)
        perm[idx], sign[idx] = p[0], s[0]
        mac_min = np.minimum(mac_min, m[0])
        tracked_prev = apply(col[i][None], p, s)
    if len(grid) == 2:
        tracked_prev = apply(weighted[:, 0], perm[:, 0], sign[:, 0])  # (n0, n_dof, n)
        for j in range(1, grid[1]):
            p, s, m = _step(tracked_prev, weighted[:, j])
            perm[:, j], sign[:, j] = p, s
            mac_min = np.minimum(mac_min, m.min(axis=0))
            tracked_prev = apply(weighted[:, j], p, s)
    elif len(grid) != 1:
        raise ValueError(f"tracking needs a 1-D or 2-D grid, got grid shape {grid}")
    return perm, sign, mac_min


def sweep(params: RigParameters, grid: Mapping[str, Sequence[float]], *, model: str = "paper") -> SweepResult:
    """Modes over a grid of one or two rig parameters, tracked by MAC.

    Parameters
    ----------
    params : RigParameters
        The rig; fields not in ``grid`` keep its values.
    grid : mapping of str to sequence of float
        One or two model fields (``"Z_g"``, ``"X_g"``, ``"k_e1"``, ``"m_s"`` ...) with their 1-D
        values (SI); two entries make an ``indexing="ij"`` grid in the mapping's order.
    model : {"paper", "two_dof"}

    Returns
    -------
    SweepResult

    Raises
    ------
    RigValidationError
        For invalid grid values (non-positive stiffness, ``|X_g| > L/2`` ...).
    """
    dofs = check_model(model)
    if not 1 <= len(grid) <= 2:
        raise ValueError(f"grid must hold 1 or 2 parameters, got {list(grid)}")
    names = tuple(grid)
    values = {}
    errors: list[dict] = []
    for name in names:
        v = np.asarray(grid[name], dtype=float)
        if v.ndim != 1 or v.size == 0:
            errors.append({"field": name, "message": f"grid values must be a non-empty 1-D sequence, got shape {v.shape}"})
            continue
        errors += check_field_values(name, v)
        values[name] = v
    if errors:
        raise RigValidationError(errors)
    mesh = np.meshgrid(*(values[n] for n in names), indexing="ij")
    overrides = dict(zip(names, mesh))
    L = overrides.get("L", params.L)
    X = overrides.get("X_g", params.X_g)
    bad = np.abs(X) > np.asarray(L) / 2.0
    if np.any(bad):
        raise RigValidationError([{"field": "X_g", "message": f"|X_g| must be <= L/2 at every grid point; "
                                   f"{int(np.sum(bad))} points violate it"}])
    inputs = model_inputs(params, overrides)
    M = mass_matrix(inputs, model)
    K = stiffness_matrix(spring_layout(inputs, model))
    sol = solve_eigen(M, K, rigid_body_vectors(model) if model == "paper" else None)
    perm, sign, mac_min = track_modes(sol.weighted)
    freqs = np.take_along_axis(sol.frequencies_hz, perm, axis=-1)
    shapes = np.take_along_axis(sol.shapes, perm[..., None, :], axis=-1) * sign[..., None, :]
    names_grid = np.take_along_axis(classify_modes(sol, model), perm, axis=-1)
    first = (0,) * len(names)
    return SweepResult(model=model, dofs=dofs, parameters=names, values=values, frequencies_hz=freqs,
                       shapes=shapes, names=[str(x) for x in names_grid[first]], names_grid=names_grid,
                       tracking_mac_min=mac_min)
