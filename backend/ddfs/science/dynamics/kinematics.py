"""Rigid-stage kinematics: slider-block and corner displacements from q (eq. 5, 8, 9).

For a point of the stage at (x, y, z) relative to the centre of gravity, small rotations
theta_gz (about z) and theta_gx (about x) and the stage translation y give the displacement

    u_x = -y_p theta_gz,   u_y = y + x_p theta_gz - z_p theta_gx,   u_z = y_p theta_gx.

Eq. 5 is the u_y row at the nuts (x = -l1 or +l2, z = -Z_g: the screw axes lie Z_g below
the centre of gravity), eq. 8 the u_x row and eq. 9 the u_z row at the slider blocks
(y = -/+ a/2, with Y_g = 0 as the paper assumes).

Sign of X_g: the paper's l1 = L/2 - X_g puts the centre of gravity *closer to screw 1* for
X_g > 0; with screw 1 at x = -L/2 the centre of gravity is at x = -X_g about the geometric
centre, z = Z_g above the plane of the screw axes.

Corners: the four accelerometers of the modal test sit on the stage corners. The paper
gives no stage dimensions, so by default the corners are taken at x = -/+ L/2, y = -/+ a/2
in the plane of the screw axes (z = 0 about the geometric centre), named

    c1 = (-L/2, -a/2), c2 = (+L/2, -a/2), c3 = (+L/2, +a/2), c4 = (-L/2, +a/2)

(c1 and c4 on the y1 side); pass ``corners`` to use measured positions.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ..errors import InvalidInput
from ..rig import RigParameters
from .model import check_model

__all__ = ["DIRECTIONS", "default_corners", "point_matrix", "is_location", "location_vector", "corner_displacements"]

DIRECTIONS = ("x", "y", "z")


def default_corners(params: RigParameters) -> dict[str, tuple[float, float, float]]:
    """Corner coordinates (x, y, z) in m about the geometric centre (see module docstring)."""
    hL, ha = params.L / 2.0, params.a / 2.0
    return {"c1": (-hL, -ha, 0.0), "c2": (hL, -ha, 0.0), "c3": (hL, ha, 0.0), "c4": (-hL, ha, 0.0)}


def point_matrix(params: RigParameters, point: Sequence[float], *, model: str = "paper",
                 X_g: float | None = None, Z_g: float | None = None) -> np.ndarray:
    """Map q to the displacement (u_x, u_y, u_z) of a stage point.

    Parameters
    ----------
    point : (x, y, z)
        Point coordinates in m about the geometric centre (not the centre of gravity).
    model : {"paper", "two_dof"}
        ``two_dof`` has no pitch DOF and ignores the centre-of-gravity offset.

    Returns
    -------
    numpy.ndarray
        Shape (3, n_dof).
    """
    dofs = check_model(model)
    xg = params.X_g if X_g is None else X_g
    zg = params.Z_g if Z_g is None else Z_g
    if model == "two_dof":
        xg = zg = 0.0
    # l1 = L/2 - X_g (eq. 5): X_g > 0 moves the centre of gravity towards screw 1, which sits
    # at x = -L/2, so the centre of gravity is at x = -X_g about the geometric centre
    x, y, z = (float(point[0]) + xg, float(point[1]), float(point[2]) - zg)
    T = np.zeros((3, len(dofs)))
    col = {d: i for i, d in enumerate(dofs)}
    T[0, col["theta_gz"]] = -y
    T[1, col["y"]] = 1.0
    T[1, col["theta_gz"]] = x
    if "theta_gx" in col:
        T[1, col["theta_gx"]] = -z
        T[2, col["theta_gx"]] = y
    return T


def location_vector(params: RigParameters, location: str, *, model: str = "paper",
                    corners: Mapping[str, Sequence[float]] | None = None,
                    X_g: float | None = None, Z_g: float | None = None) -> np.ndarray:
    """Row vector b with b . q = the displacement at ``location``.

    The same vector, transposed, is the generalised force of a unit force applied there
    (virtual work), which makes model FRFs reciprocal.

    Parameters
    ----------
    location : str
        A DOF name (``"y1"``, ``"theta_gx"``...), or a corner and direction ``"c1.z"``; a bare
        corner name means its y (feed) direction. In ``two_dof``, ``"y1"``/``"y2"`` are the
        stage points where the screws act (x = -/+ L/2).

    Returns
    -------
    numpy.ndarray
        Shape (n_dof,).
    """
    dofs = check_model(model)
    if location in dofs:
        b = np.zeros(len(dofs))
        b[dofs.index(location)] = 1.0
        return b
    if model == "two_dof" and location in ("y1", "y2"):
        hL = params.L / 2.0
        return np.array([1.0, -hL if location == "y1" else hL])
    corner_map = dict(corners) if corners is not None else default_corners(params)
    if not is_location(params, location, model=model, corners=corner_map):
        raise InvalidInput(
            f"unknown location {location!r}: use a DOF {list(dofs)} or a corner "
            f"{sorted(corner_map)} with a direction, e.g. 'c1.z'")
    name, _, direction = location.partition(".")
    T = point_matrix(params, corner_map[name], model=model, X_g=X_g, Z_g=Z_g)
    return T[DIRECTIONS.index(direction or "y")]


def is_location(params: RigParameters, location: str, *, model: str = "paper",
                corners: Mapping[str, Sequence[float]] | None = None) -> bool:
    """Whether ``location`` is a point of ``model`` that :func:`location_vector` can map: one of
    its DOFs (``y1``/``y2`` in ``two_dof`` too), or a corner of ``corners`` (default the stage's)
    with a direction x, y or z (none: y)."""
    dofs = check_model(model)
    if location in dofs or (model == "two_dof" and location in ("y1", "y2")):
        return True
    corner_map = corners if corners is not None else default_corners(params)
    name, _, direction = location.partition(".")
    return name in corner_map and (direction or "y") in DIRECTIONS


def corner_displacements(params: RigParameters, q, *, model: str = "paper",
                         corners: Mapping[str, Sequence[float]] | None = None,
                         X_g: float | None = None, Z_g: float | None = None) -> dict[str, np.ndarray]:
    """Displacements of the stage corners from generalised coordinates (eq. 8-9).

    Parameters
    ----------
    q : array_like
        Shape ``(n_dof,)`` or ``(n_dof, n)`` (e.g. mode shapes as columns), real or complex.

    Returns
    -------
    dict of str to numpy.ndarray
        ``{corner: array of shape (3,) or (3, n)}``, rows (u_x, u_y, u_z) in m per unit q.
    """
    q = np.asarray(q)
    dofs = check_model(model)
    if q.shape[0] != len(dofs):
        raise InvalidInput(f"q must have {len(dofs)} rows ({list(dofs)}), got shape {q.shape}")
    corner_map = dict(corners) if corners is not None else default_corners(params)
    return {name: point_matrix(params, p, model=model, X_g=X_g, Z_g=Z_g) @ q for name, p in corner_map.items()}
