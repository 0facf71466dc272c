"""Natural frequencies, mass-normalised mode shapes and energy-based mode names.

The generalised problem K phi = omega^2 M phi (eq. 17-18) is solved in standard form:
with M diagonal (both models), A = M^-1/2 K M^-1/2 is symmetric, its orthonormal
eigenvectors v give the mass-normalised shapes phi = M^-1/2 v (phi^T M phi = I), and
v_j^2 = m_j phi_j^2 is directly the share of mode r's kinetic energy carried by DOF j.

The paper model's rigid-body direction [1, 1, 1, 0, 0] is deflated exactly (Householder
reflection in the standard form), so the rigid mode comes out at exactly 0 Hz and the
remaining (n-1) x (n-1) problem is solved. Large batches (sweeps) use a vectorised cyclic
Jacobi iteration, which runs all grid points at once in numpy and is accurate to a few ulps
of the largest eigenvalue; small batches use ``numpy.linalg.eigh``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..rig import RigParameters
from .model import check_model, mass_matrix, model_inputs, rigid_body_vectors, spring_layout, stiffness_matrix

__all__ = [
    "MODE_NAMES",
    "COUPLED_SHARE",
    "Mode",
    "ModalResult",
    "EigenSolution",
    "solve_eigen",
    "classify_modes",
    "modes",
]

#: The paper's words for the modes (Tables 3 and 4).
MODE_NAMES: tuple[str, ...] = (
    "axial", "axial and torsion", "low-order torsion", "high-order torsion", "pitch", "pitch and torsion",
)

#: Kinetic-energy share of the torsion family above which an axial or pitch mode is called
#: "... and torsion". 5 % is where a coupled motion is visible in a measured corner shape.
COUPLED_SHARE = 0.05

#: A mode whose eigenvalue is below this fraction of the largest one is a rigid-body mode.
RIGID_EIGENVALUE_RATIO = 1e-10

#: Batches at least this large use the vectorised Jacobi solver; smaller ones LAPACK.
JACOBI_MIN_BATCH = 256

_JACOBI_MAX_SWEEPS = 12


@dataclass(frozen=True)
class EigenSolution:
    """Batched eigen-solution of one model.

    Attributes
    ----------
    omega2 : numpy.ndarray
        Shape ``(*batch, n)``, eigenvalues omega^2 in (rad/s)^2, ascending.
    shapes : numpy.ndarray
        Shape ``(*batch, n, n)``, mass-normalised shapes phi (columns), phi^T M phi = I.
    weighted : numpy.ndarray
        Shape ``(*batch, n, n)``, standard-form eigenvectors v = M^1/2 phi (orthonormal);
        v**2 are the kinetic-energy shares per DOF.
    mass_diagonal : numpy.ndarray
        Shape ``(*batch, n)``.
    """

    omega2: np.ndarray
    shapes: np.ndarray
    weighted: np.ndarray
    mass_diagonal: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        """sqrt(omega^2) / 2 pi, Hz, shape ``(*batch, n)`` (tiny negative round-off clipped to 0)."""
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / (2.0 * np.pi)


def _jacobi_eigh(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cyclic Jacobi eigen-solution of a batch of small symmetric matrices.

    The matrix is held as n x n contiguous vectors over the batch, so every rotation is a
    handful of whole-batch vector operations; only the lower triangle is rotated (symmetry).
    Converges quadratically; iteration stops when the off-diagonal norm of every matrix is
    below 1e-14 of its Frobenius norm.

    Parameters
    ----------
    A : numpy.ndarray
        Shape ``(B, n, n)``, symmetric.

    Returns
    -------
    w : numpy.ndarray
        Shape ``(B, n)``, unsorted eigenvalues.
    V : numpy.ndarray
        Shape ``(B, n, n)``, orthonormal eigenvectors (columns).
    """
    B, n, _ = A.shape
    a = [[np.ascontiguousarray(A[:, i, j]) for j in range(n)] for i in range(n)]
    v = [[np.full(B, 1.0 if i == j else 0.0) for j in range(n)] for i in range(n)]
    scale = np.einsum("bij,bij->b", A, A)
    zero = np.zeros(B)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(_JACOBI_MAX_SWEEPS):
            off = sum(a[p][q] ** 2 for p in range(n) for q in range(p + 1, n))
            if np.all(off <= 1e-28 * scale):
                break
            for p in range(n - 1):
                for q in range(p + 1, n):
                    apq = a[p][q]
                    tau = (a[q][q] - a[p][p]) / (2.0 * apq)
                    t = np.copysign(1.0, tau) / (np.abs(tau) + np.sqrt(1.0 + tau * tau))
                    t[~np.isfinite(t)] = 0.0  # apq == 0 (nothing to rotate) or tau overflow
                    c = 1.0 / np.sqrt(1.0 + t * t)
                    s = t * c
                    ta = t * apq
                    a[p][p] = a[p][p] - ta
                    a[q][q] = a[q][q] + ta
                    a[p][q] = a[q][p] = zero
                    for k in range(n):
                        if k != p and k != q:
                            akp, akq = a[k][p], a[k][q]
                            a[k][p] = a[p][k] = c * akp - s * akq
                            a[k][q] = a[q][k] = s * akp + c * akq
                        vkp, vkq = v[k][p], v[k][q]
                        v[k][p] = c * vkp - s * vkq
                        v[k][q] = s * vkp + c * vkq
    w = np.stack([a[i][i] for i in range(n)], axis=-1)
    V = np.stack([np.stack(row, axis=-1) for row in v], axis=-2)
    return w, V


def _eigh_batch(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted eigen-solution of symmetric matrices of shape ``(B, n, n)``."""
    if A.shape[-1] == 0:
        return np.zeros(A.shape[:-1]), A.copy()
    if A.shape[0] >= JACOBI_MIN_BATCH and A.shape[-1] > 1:
        w, V = _jacobi_eigh(A)
        order = np.argsort(w, axis=-1)
        w = np.take_along_axis(w, order, axis=-1)
        V = np.take_along_axis(V, order[:, None, :], axis=-1)
        return w, V
    return np.linalg.eigh(A)


def solve_eigen(M: np.ndarray, K: np.ndarray, rigid: np.ndarray | None = None) -> EigenSolution:
    """Solve K phi = omega^2 M phi for a batch of diagonal-M systems (eq. 17-18).

    Parameters
    ----------
    M, K : numpy.ndarray
        Shape ``(*batch, n, n)``; M diagonal positive, K symmetric positive semi-definite.
    rigid : numpy.ndarray, optional
        Shape ``(n, 1)``: a known null vector of K (the rigid-body mode), deflated exactly.

    Returns
    -------
    EigenSolution
        Modes sorted by frequency; each shape's sign is chosen so that its component with the
        largest kinetic-energy share is positive.
    """
    M = np.asarray(M, dtype=float)
    K = np.asarray(K, dtype=float)
    batch = M.shape[:-2]
    n = M.shape[-1]
    Mf = M.reshape(-1, n, n)
    m = np.diagonal(Mf, axis1=-2, axis2=-1)
    if np.count_nonzero(Mf) != np.count_nonzero(m):
        raise ValueError("solve_eigen needs a diagonal mass matrix (both DDFS models have one)")
    if np.any(m <= 0):
        raise ValueError(f"mass matrix diagonal must be > 0, got min {m.min()!r}")
    d = 1.0 / np.sqrt(m)
    A = d[:, :, None] * K.reshape(-1, n, n) * d[:, None, :]
    A = 0.5 * (A + np.swapaxes(A, -1, -2))
    if rigid is not None and rigid.shape[-1] == 1:
        # u = M^1/2 r / |M^1/2 r| spans A's null space; the reflection H = I - 2 w w^T maps u
        # to e_1, so H A H = diag(0, A_red) up to round-off and only A_red is solved.
        # H A H is applied as rank-one updates (cheaper than batched 5x5 products).
        u = np.sqrt(m) * rigid[:, 0]
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        wv = u.copy()
        wv[:, 0] -= 1.0
        wn = np.linalg.norm(wv, axis=-1, keepdims=True)
        wv = np.where(wn > 1e-12, wv / np.where(wn > 1e-12, wn, 1.0), 0.0)
        Aw = np.einsum("bij,bj->bi", A, wv)
        wAw = np.einsum("bi,bi->b", wv, Aw)
        Ah = (A - 2.0 * wv[:, :, None] * Aw[:, None, :] - 2.0 * Aw[:, :, None] * wv[:, None, :]
              + 4.0 * wAw[:, None, None] * wv[:, :, None] * wv[:, None, :])
        red = Ah[:, 1:, 1:]
        lam_r, V_r = _eigh_batch(0.5 * (red + np.swapaxes(red, -1, -2)))
        lam = np.concatenate([np.zeros((lam_r.shape[0], 1)), lam_r], axis=-1)
        Vfull = np.zeros_like(A)
        Vfull[:, 0, 0] = 1.0
        Vfull[:, 1:, 1:] = V_r
        V = Vfull - 2.0 * wv[:, :, None] * np.einsum("bi,bij->bj", wv, Vfull)[:, None, :]
    else:
        lam, V = _eigh_batch(A)
    # sign: the DOF holding the largest kinetic-energy share is positive
    dominant = np.argmax(V**2, axis=-2)
    sign = np.sign(np.take_along_axis(V, dominant[:, None, :], axis=-2))
    sign[sign == 0] = 1.0
    V = V * sign
    phi = d[:, :, None] * V
    return EigenSolution(
        omega2=lam.reshape(batch + (n,)),
        shapes=phi.reshape(batch + (n, n)),
        weighted=V.reshape(batch + (n, n)),
        mass_diagonal=m.reshape(batch + (n,)),
    )


def classify_modes(sol: EigenSolution, model: str = "paper") -> np.ndarray:
    """Name each mode in the paper's words from its kinetic-energy shares.

    The kinetic energy of mode r splits over the DOFs as v_jr^2 (they sum to 1). The nuts'
    share is split into a common part (y1 + y2, pushing the stage along y) and a differential
    part (y2 - y1, twisting it) in proportion to the squared common and differential
    amplitudes. Then, with A = y share + common nut share, T = theta_gz share + differential
    nut share and P = theta_gx share:

    - omega^2 ~ 0: ``axial`` (the rigid-body translation);
    - P largest: ``pitch`` (``pitch and torsion`` when T >= COUPLED_SHARE);
    - A >= T: ``axial`` (``axial and torsion`` when T >= COUPLED_SHARE);
    - otherwise a torsion mode: ``low-order torsion`` when the stage yaw carries more energy
      than the nuts' differential motion (the nuts follow the yawing stage), else
      ``high-order torsion`` (the nuts twist against the stage on the screw springs).

    Parameters
    ----------
    sol : EigenSolution
    model : {"paper", "two_dof"}

    Returns
    -------
    numpy.ndarray of str
        Shape ``(*batch, n)``.
    """
    check_model(model)
    share = sol.weighted**2  # (*batch, n_dof, n_modes)
    phi = sol.shapes
    if model == "paper":
        c2 = (0.5 * (phi[..., 0, :] + phi[..., 1, :])) ** 2
        d2 = (0.5 * (phi[..., 1, :] - phi[..., 0, :])) ** 2
        nuts = share[..., 0, :] + share[..., 1, :]
        denom = np.where(c2 + d2 > 0, c2 + d2, 1.0)
        nut_common, nut_diff = nuts * c2 / denom, nuts * d2 / denom
        s_y, s_gz, s_gx = share[..., 2, :], share[..., 3, :], share[..., 4, :]
    else:
        nut_common = nut_diff = np.zeros(share.shape[:-2] + share.shape[-1:])
        s_y, s_gz = share[..., 0, :], share[..., 1, :]
        s_gx = np.zeros_like(s_y)
    A = s_y + nut_common
    T = s_gz + nut_diff
    P = s_gx
    lam_max = np.max(np.abs(sol.omega2), axis=-1, keepdims=True)
    rigid = sol.omega2 <= RIGID_EIGENVALUE_RATIO * lam_max
    coupled = T >= COUPLED_SHARE
    return np.select(
        [rigid,
         (P >= A) & (P >= T) & coupled, (P >= A) & (P >= T),
         (A >= T) & coupled, A >= T,
         s_gz >= nut_diff],
        ["axial", "pitch and torsion", "pitch", "axial and torsion", "axial", "low-order torsion"],
        default="high-order torsion",
    )


@dataclass(frozen=True)
class Mode:
    """One natural mode.

    Attributes
    ----------
    index : int
        0-based position in order of frequency.
    frequency_hz : float
    name : str
        One of :data:`MODE_NAMES`.
    shape : dict of str to float
        Mass-normalised shape per DOF (m/sqrt(kg) for translations, rad/sqrt(kg m^2) for angles).
    energy_share : dict of str to float
        Share of the mode's kinetic energy per DOF (sums to 1).
    strain_share : dict of str to float
        Share of the mode's strain energy per spring group (``screw_1``, ``screw_2``,
        ``guides_x``, ``guides_z``); empty for the rigid-body mode.
    """

    index: int
    frequency_hz: float
    name: str
    shape: dict[str, float]
    energy_share: dict[str, float]
    strain_share: dict[str, float]

    def to_dict(self) -> dict:
        return {"index": self.index, "frequency_hz": self.frequency_hz, "name": self.name,
                "shape": dict(self.shape), "energy_share": dict(self.energy_share),
                "strain_share": dict(self.strain_share)}


@dataclass(frozen=True)
class ModalResult:
    """Modes of one rig configuration.

    Attributes
    ----------
    model : str
    dofs : tuple of str
    configuration : dict
        ``{"X_g": m, "Z_g": m}`` used.
    frequencies_hz : numpy.ndarray
        Shape (n,), ascending.
    shapes : numpy.ndarray
        Shape (n_dof, n), mass-normalised columns.
    modes : list of Mode
    """

    model: str
    dofs: tuple[str, ...]
    configuration: dict[str, float]
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    modes: list[Mode] = field(default_factory=list)

    @property
    def names(self) -> list[str]:
        return [m.name for m in self.modes]

    def to_dict(self) -> dict:
        return {"model": self.model, "dofs": list(self.dofs), "configuration": dict(self.configuration),
                "modes": [m.to_dict() for m in self.modes]}


def _strain_groups(names: tuple[str, ...]) -> dict[str, list[int]]:
    groups: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        key = n if n.startswith("screw") else ("guides_x" if n.startswith("guide_x") else "guides_z")
        groups.setdefault(key, []).append(i)
    return groups


def modes(params: RigParameters, *, model: str = "paper", Z_g: float | None = None,
          X_g: float | None = None) -> ModalResult:
    """Natural frequencies, mass-normalised shapes and names of one rig (eq. 17-18).

    Parameters
    ----------
    params : RigParameters
    model : {"paper", "two_dof"}
    Z_g, X_g : float, optional
        Centre-of-gravity height and x offset (m) replacing the rig's; ``|X_g| <= L/2``.

    Returns
    -------
    ModalResult
    """
    dofs = check_model(model)
    overrides = {}
    for name, value in (("Z_g", Z_g), ("X_g", X_g)):
        if value is not None:
            v = float(value)
            if not np.isfinite(v):
                raise ValueError(f"{name} must be finite, got {value!r}")
            overrides[name] = v
    xg = overrides.get("X_g", params.X_g)
    if abs(xg) > params.L / 2:
        raise ValueError(f"|X_g| must be <= L/2 = {params.L / 2!r} m, got {xg!r}")
    inputs = model_inputs(params, overrides)
    layout = spring_layout(inputs, model)
    M = mass_matrix(inputs, model)
    K = stiffness_matrix(layout)
    sol = solve_eigen(M, K, rigid_body_vectors(model) if model == "paper" else None)
    names = classify_modes(sol, model)
    freqs = sol.frequencies_hz
    strain = layout.strain_energy(sol.shapes)
    groups = _strain_groups(layout.names)
    out = []
    for r in range(len(dofs)):
        total = float(strain[:, r].sum())
        strain_share = {} if names[r] == "axial" and sol.omega2[r] == 0.0 else {
            g: float(strain[idx, r].sum() / total) for g, idx in groups.items()} if total > 0 else {}
        out.append(Mode(
            index=r, frequency_hz=float(freqs[r]), name=str(names[r]),
            shape={dof: float(sol.shapes[j, r]) for j, dof in enumerate(dofs)},
            energy_share={dof: float(sol.weighted[j, r] ** 2) for j, dof in enumerate(dofs)},
            strain_share=strain_share,
        ))
    config = {"X_g": float(xg) if model == "paper" else 0.0,
              "Z_g": float(overrides.get("Z_g", params.Z_g)) if model == "paper" else 0.0}
    return ModalResult(model=model, dofs=dofs, configuration=config, frequencies_hz=freqs,
                       shapes=sol.shapes, modes=out)
