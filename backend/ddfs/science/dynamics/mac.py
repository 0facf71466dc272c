"""Modal assurance criterion between two sets of shapes."""

from __future__ import annotations

import numpy as np

__all__ = ["mac"]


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
        raise ValueError(f"phi_a and phi_b must have the same number of points (rows), got {a.shape[-2]} and {b.shape[-2]}")
    cross = np.abs(np.swapaxes(a.conj(), -1, -2) @ b) ** 2
    na = np.sum(np.abs(a) ** 2, axis=-2)
    nb = np.sum(np.abs(b) ** 2, axis=-2)
    denom = na[..., :, None] * nb[..., None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(denom > 0, cross / np.where(denom > 0, denom, 1.0), 0.0)
    return np.clip(out, 0.0, 1.0)
