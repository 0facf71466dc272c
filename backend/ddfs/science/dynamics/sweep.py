"""Vectorised parameter sweeps with modes tracked across the grid by MAC.

All grid points are assembled and solved at once (:func:`~.modal.solve_model` on the
whole batch). Sorting by frequency swaps curves wherever two modes cross or come close;
tracking instead follows each mode's *shape*: at every step the modes of a point are
matched to those of its predecessor by the permutation that maximises the summed MAC.
The MAC is taken on the mass-weighted shapes v = M^1/2 phi, so that translations (m) and
rotations (rad) are compared on the common scale of kinetic energy.

On a 2-D grid the first column is tracked along axis 0, then every row along axis 1 from
its first point. The MACs of all neighbouring pairs are computed at once; only the
composition of the local matches walks the grid, and only where a mode changes place.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..errors import InvalidInput
from ..rig import RigParameters, RigValidationError, check_field_values, x_g_beyond_half_l
from .modal import MODE_NAMES, dominant_signs, mode_codes, solve_model
from .model import check_model, model_inputs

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


def _local_matches(prev: np.ndarray, cur: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Match the sorted modes of neighbouring points by MAC, all pairs at once.

    Parameters
    ----------
    prev, cur : numpy.ndarray
        Shape ``(n_dof, n, *pairs)``, batch last: mass-weighted shapes (unit columns) of the
        two points of every neighbouring pair.

    Returns
    -------
    match : numpy.ndarray
        Shape ``(*pairs, n)``: sorted mode s of ``prev`` continues as sorted mode match[s] of ``cur``.
    sign : numpy.ndarray
        Shape ``(*pairs, n)``: the sign of that continuation's dot product.
    mac : numpy.ndarray
        Shape ``(*pairs, n)``: its MAC.

    Notes
    -----
    Most neighbours keep the sorted order: when every mode's MAC with the same sorted mode
    of the neighbour exceeds 0.5, the identity is the optimal match (see
    :func:`_best_permutation`), and only those diagonal MACs are computed. The full MAC
    matrix is formed only at the remaining pairs.
    """
    n = prev.shape[1]
    diag = prev[0] * cur[0]
    for j in range(1, prev.shape[0]):
        diag += prev[j] * cur[j]
    diag = np.moveaxis(diag, 0, -1)  # (*pairs, n)
    mac = diag * diag
    match = np.broadcast_to(np.arange(n), mac.shape)
    hard = ~np.all(mac > 0.5, axis=-1)
    if np.any(hard):
        at = np.nonzero(hard)
        p = np.moveaxis(prev[(slice(None), slice(None)) + at], -1, 0)  # (H, n_dof, n)
        c = np.moveaxis(cur[(slice(None), slice(None)) + at], -1, 0)
        dots = np.swapaxes(p, -1, -2) @ c
        m = _best_permutation(dots**2)
        match = match.copy()
        match[at] = m
        diag = diag.copy()
        diag[at] = np.take_along_axis(dots, m[..., None], axis=-1)[..., 0]
        mac = diag * diag
    return match, np.where(diag < 0, -1.0, 1.0), mac


def _chain(match: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Compose local matches along axis 0: perm[0] = start, perm[i] = match[i - 1][perm[i - 1]].

    ``match`` has shape (steps, ..., n) and ``start`` (..., n). Only steps where some mode
    changes place cost a composition; most steps of a fine grid keep the order.
    """
    n = match.shape[-1]
    moves = np.any(match != np.arange(n), axis=tuple(range(1, match.ndim)))
    perm = np.empty((match.shape[0] + 1,) + start.shape, dtype=match.dtype)
    perm[0] = cur = start
    for i in range(match.shape[0]):
        if moves[i]:
            cur = np.take_along_axis(match[i], cur, axis=-1)
        perm[i + 1] = cur
    return perm


def _follow(match: np.ndarray, sign: np.ndarray, mac: np.ndarray, start_perm: np.ndarray,
            start_sign: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tracked permutation, signs and matched MACs along axis 0 from local matches."""
    if np.all(match == np.arange(match.shape[-1])) and np.all(start_perm == np.arange(match.shape[-1])):
        perm = np.broadcast_to(start_perm, (match.shape[0] + 1,) + match.shape[1:])
        step_sign, step_mac = sign, mac  # nothing changes place: no composition needed
    else:
        perm = _chain(match, np.broadcast_to(start_perm, match.shape[1:]))
        step_sign = np.take_along_axis(sign, perm[:-1], axis=-1)
        step_mac = np.take_along_axis(mac, perm[:-1], axis=-1)
    signs = np.empty((match.shape[0] + 1,) + match.shape[1:])
    signs[0] = start_sign
    np.cumprod(step_sign, axis=0, out=signs[1:])
    signs[1:] *= start_sign
    return np.broadcast_to(perm, signs.shape), signs, step_mac


def track_modes(weighted: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tracking permutation for a 1-D or 2-D grid of mass-weighted shapes.

    At every pair of neighbouring points the sorted modes are matched by the permutation that
    maximises the summed MAC; the tracked order follows by composing these local matches
    from the first point (along axis 0 for the first column of a 2-D grid, then along axis 1
    for every row). Matching a point to its predecessor's tracked order, as a sequential
    walk would, gives the same permutations, since MAC rows are only reordered.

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
    if len(grid) not in (1, 2):
        raise InvalidInput(f"tracking needs a 1-D or 2-D grid, got grid shape {grid}")
    wt = np.moveaxis(weighted, (-2, -1), (0, 1))  # batch last: a view of the solver's storage
    first = wt[(slice(None), slice(None), slice(None)) + (0,) * (len(grid) - 1)]  # axis 0 (column 0)
    mac_min = np.ones(n)
    identity, plus = np.arange(n), np.ones(n)
    if grid[0] > 1:
        m, s, c = _local_matches(first[..., :-1], first[..., 1:])
        perm0, sign0, step_mac = _follow(m, s, c, identity, plus)
        mac_min = np.minimum(mac_min, step_mac.min(axis=0))
    else:
        perm0, sign0 = identity[None], plus[None]
    if len(grid) == 1:
        return perm0, sign0, mac_min
    if grid[1] == 1:
        return perm0[:, None], sign0[:, None], mac_min
    m, s, c = _local_matches(wt[..., :-1], wt[..., 1:])  # (G0, G1 - 1, n)
    perm, sign, step_mac = _follow(np.swapaxes(m, 0, 1), np.swapaxes(s, 0, 1), np.swapaxes(c, 0, 1),
                                   perm0, sign0)
    mac_min = np.minimum(mac_min, step_mac.min(axis=(0, 1)))
    return np.swapaxes(perm, 0, 1), np.swapaxes(sign, 0, 1), mac_min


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
        raise InvalidInput(f"grid must hold 1 or 2 parameters, got {list(grid)}")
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
    bad = x_g_beyond_half_l(X, L)
    if np.any(bad):
        raise RigValidationError([{"field": "X_g", "message": f"|X_g| must be <= L/2 at every grid point; "
                                   f"{int(np.sum(bad))} points violate it"}])
    # signs are fixed by continuity along the grid (track_modes), from the first point's
    # convention: the DOF with the largest kinetic-energy share positive, as in modes()
    sol, _ = solve_model(model_inputs(params, overrides), model, normalise_signs=False)
    perm, sign, mac_min = track_modes(sol.weighted)
    first = (0,) * len(names)
    sign = sign * dominant_signs(sol.weighted[first].T[:, :, None])[:, 0]  # (DOF, mode) -> mode-major
    codes = mode_codes(sol, model)
    freqs = sol.frequencies_hz
    # the shapes phi = M^-1/2 v, formed once, in place of the solution's weighted shapes v,
    # which are no longer needed (this function owns them): (mode, DOF, *grid) storage, where
    # every mode is one contiguous block
    shapes = sol.weighted
    storage = np.moveaxis(shapes, (-1, -2), (0, 1))
    storage /= np.sqrt(np.moveaxis(sol.mass_diagonal, -1, 0))[None]
    if np.any(perm != np.arange(perm.shape[-1])):  # some mode changes place somewhere
        freqs = np.take_along_axis(freqs, perm, axis=-1)
        shapes = np.take_along_axis(shapes, perm[..., None, :], axis=-1)
        shapes *= sign[..., None, :]
        codes = np.take_along_axis(codes, perm, axis=-1)
    else:
        storage *= np.moveaxis(sign, -1, 0)[:, None]
    names_grid = np.asarray(MODE_NAMES, dtype=object)[codes]
    return SweepResult(model=model, dofs=dofs, parameters=names, values=values, frequencies_hz=freqs,
                       shapes=shapes, names=[str(x) for x in names_grid[first]], names_grid=names_grid,
                       tracking_mac_min=mac_min)
