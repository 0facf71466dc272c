"""Natural frequencies, mass-normalised mode shapes and energy-based mode names.

The generalised problem K phi = omega^2 M phi (eq. 17-18) is solved in standard form:
with M diagonal (both models), A = M^-1/2 K M^-1/2 is symmetric, its orthonormal
eigenvectors v give the mass-normalised shapes phi = M^-1/2 v (phi^T M phi = I), and
v_j^2 = m_j phi_j^2 is directly the share of mode r's kinetic energy carried by DOF j.

The paper model's rigid-body direction [1, 1, 1, 0, 0] is deflated exactly (the columns of
a Householder reflection span its complement in the standard form), so the rigid mode comes
out at exactly 0 Hz and the remaining (n-1) x (n-1) problem is solved.

Batches are solved batch last: every matrix entry is one contiguous vector over the batch.
:func:`solve_model` assembles the reduced stiffness straight from the springs
(no M, no K), :func:`solve_eigen` takes matrices. Large batches (sweeps) use the vectorised
cyclic Jacobi iteration of :mod:`.jacobi`, which runs all grid points at once in numpy and
is accurate to a few ulps of the largest eigenvalue; small batches use ``numpy.linalg.eigh``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..errors import InvalidInput
from ..rig import RigParameters, x_g_error
from .jacobi import jacobi_eigh
from .model import SpringLayout, check_model, mass_diagonal, model_inputs, rigid_body_vectors, spring_layout

__all__ = [
    "MODE_NAMES",
    "COUPLED_SHARE",
    "Mode",
    "ModalResult",
    "EigenSolution",
    "solve_eigen",
    "solve_model",
    "classify_modes",
    "mode_codes",
    "mode_roles",
    "role_of_name",
    "MODE_ROLES",
    "modes",
]

#: The paper's words for the modes (Tables 3 and 4).
MODE_NAMES: tuple[str, ...] = (
    "axial", "axial and torsion", "low-order torsion", "high-order torsion", "pitch", "pitch and torsion",
)

#: The identities a mode can have (:func:`mode_roles`): one of each per configuration of the
#: 5-DOF model (the rigid-body translation, the axial mode, the two torsion modes, pitch).
MODE_ROLES: tuple[str, ...] = ("rigid", "axial", "low-order torsion", "high-order torsion", "pitch")

#: Kinetic-energy share of the torsion family above which an axial or pitch mode is called
#: "... and torsion". 5 % is where a coupled motion is visible in a measured corner shape.
COUPLED_SHARE = 0.05

#: A mode whose eigenvalue is below this fraction of the largest one is a rigid-body mode.
RIGID_EIGENVALUE_RATIO = 1e-10

#: Batches at least this large use the vectorised Jacobi solver; smaller ones LAPACK.
JACOBI_MIN_BATCH = 256

@dataclass(frozen=True)
class EigenSolution:
    """Batched eigen-solution of one model.

    Attributes
    ----------
    omega2 : numpy.ndarray
        Shape ``(*batch, n)``, eigenvalues omega^2 in (rad/s)^2, ascending.
    shapes : numpy.ndarray
        Shape ``(*batch, n, n)``, mass-normalised shapes phi (columns), phi^T M phi = I
        (a cached property).
    weighted : numpy.ndarray
        Shape ``(*batch, n, n)``, standard-form eigenvectors v = M^1/2 phi (orthonormal);
        v**2 are the kinetic-energy shares per DOF.
    mass_diagonal : numpy.ndarray
        Shape ``(*batch, n)``.
    """

    omega2: np.ndarray
    weighted: np.ndarray
    mass_diagonal: np.ndarray

    @functools.cached_property
    def shapes(self) -> np.ndarray:
        """Shape ``(*batch, n, n)``: phi = M^-1/2 v, derived on first use (a sweep forms its
        own tracked copy instead)."""
        return self.weighted / np.sqrt(self.mass_diagonal)[..., :, None]

    @property
    def frequencies_hz(self) -> np.ndarray:
        """sqrt(omega^2) / 2 pi, Hz, shape ``(*batch, n)`` (tiny negative round-off clipped to 0)."""
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / (2.0 * np.pi)


def _eigh_batch_last(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ascending eigen-solution of symmetric matrices stored batch last, shape ``(k, k, B)``.

    Only the lower triangle is read; A is overwritten. Returns w of shape (k, B) and the eigenvectors
    mode-major, shape (k, k, B): V[j, :, b] belongs to w[j, b].
    """
    k, _, B = A.shape
    if k == 0:
        return np.zeros((0, B)), np.zeros((0, 0, B))
    if B >= JACOBI_MIN_BATCH and k > 1:
        w, V = jacobi_eigh(A, overwrite_a=True)  # A is the caller's scratch
        # odd-even transposition sort of the k eigenpairs, vectorised over the batch (an
        # argsort along the short strided axis costs more than the whole network)
        for sweep_ in range(k):
            for i in range(sweep_ % 2, k - 1, 2):
                swap = w[i] > w[i + 1]
                if np.any(swap):
                    w[i], w[i + 1] = np.where(swap, w[i + 1], w[i]), np.where(swap, w[i], w[i + 1])
                    V[i], V[i + 1] = np.where(swap, V[i + 1], V[i]), np.where(swap, V[i], V[i + 1])
        return w, V
    w, V = np.linalg.eigh(np.moveaxis(A, -1, 0))  # (B, k), (B, k_row, k_mode)
    return np.moveaxis(w, 0, -1), np.ascontiguousarray(np.moveaxis(V, (0, 1, 2), (2, 1, 0)))


def _householder_complement(u: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the complement of unit vectors u, shape (n, B) -> (n, n-1, B).

    The reflection H = I - 2 w w^T with w = (u - e_1)/|u - e_1| maps e_1 to u, so its columns
    2..n span u's orthogonal complement exactly (to round-off), whatever u is.
    """
    n, B = u.shape
    w = u.copy()
    w[0] -= 1.0
    norm = np.sqrt(np.sum(w * w, axis=0))
    ok = norm > 1e-12  # u = e_1 already: H = I
    w = np.where(ok, w / np.where(ok, norm, 1.0), 0.0)
    Q = -2.0 * w[:, None, :] * w[None, 1:, :]
    for j in range(1, n):
        Q[j, j - 1] += 1.0
    return Q


def _congruence(T: np.ndarray, K: np.ndarray) -> np.ndarray:
    """T^T K T for batch-last K (n, n, B) and T either shared (n, k) or per point (n, k, B)."""
    n, _, B = K.shape
    if T.ndim == 2:
        # two GEMMs over the whole batch: Y[i, l, b] = sum_j T[j, i] K[j, l, b], then T^T Y[i]
        Y = (T.T @ K.reshape(n, n * B)).reshape(T.shape[1], n, B)
        return np.matmul(T.T, Y)
    return np.einsum("jib,jlb,lkb->ikb", T, K, T, optimize=True)


def _apply_basis(T: np.ndarray, V: np.ndarray, out: np.ndarray) -> None:
    """out[m] = T V[m] for mode-major V (m, k, B) and T shared (n, k) or per point (n, k, B)."""
    if T.ndim == 2:
        np.matmul(T, V, out=out)
    else:
        np.einsum("nkb,mkb->mnb", T, V, optimize=True, out=out)


def _mass_columns(m: np.ndarray) -> np.ndarray:
    """The mass diagonal, batch last (n, B), checked positive; one column when the whole batch
    shares it (sweeps of geometry or stiffness), so one basis serves every point."""
    if np.any(m <= 0):
        raise InvalidInput(f"masses and inertias (the mass matrix diagonal) must be > 0, got min {m.min()!r}")
    if m.shape[1] > 1 and np.all(m == m[:, :1]):
        return m[:, :1]
    return m


def dominant_signs(V: np.ndarray) -> np.ndarray:
    """The sign convention of the modes: +1 or -1 per mode, making the component of largest
    kinetic-energy share positive. V is mode-major, (mode, DOF, B); returns (mode, B).

    A running maximum over the few DOFs (argmax along the short strided axis is slow); ties
    go to the first DOF."""
    dominant = V[:, 0].copy()
    for j in range(1, V.shape[1]):
        dominant = np.where(np.abs(V[:, j]) > np.abs(dominant), V[:, j], dominant)
    return np.where(dominant < 0, -1.0, 1.0)


def _standard_basis(m: np.ndarray, rigid: np.ndarray | None):
    """The reduced standard coordinates x of K phi = omega^2 M phi, for M = diag(m).

    Parameters
    ----------
    m : numpy.ndarray
        Shape (n, B) or (n, 1): the mass diagonal, batch last (one column: shared by the batch).
    rigid : numpy.ndarray or None
        Shape (n, 1): a null vector of K to deflate.

    Returns
    -------
    u : numpy.ndarray or None
        Shape like m: the unit rigid-body vector in standard form, M^1/2 r / |M^1/2 r|.
    Q : numpy.ndarray
        Orthonormal basis of the standard-form subspace solved (u's complement), (n, k) when
        shared, else (n, k, B).
    T : numpy.ndarray
        M^-1/2 Q: maps x to q, shaped like Q.
    """
    n = m.shape[0]
    sqrt_m = np.sqrt(m)
    u = None
    if rigid is not None and rigid.shape[-1] == 1:
        # u spans the null space of the standard form M^-1/2 K M^-1/2; only its orthogonal
        # complement Q is solved, so the rigid mode comes out at exactly 0 Hz.
        u = sqrt_m * rigid[:, :1]
        u = u / np.sqrt(np.sum(u * u, axis=0))
        Q = _householder_complement(u)
    else:
        Q = np.broadcast_to(np.eye(n)[:, :, None], (n, n, m.shape[1]))
    T = Q / sqrt_m[:, None, :]
    if m.shape[1] == 1:
        return u, Q[:, :, 0], T[:, :, 0]
    return u, Q, T


def _finish(red: np.ndarray, m: np.ndarray, u: np.ndarray | None, Q: np.ndarray,
            batch: tuple[int, ...], normalise_signs: bool = True) -> EigenSolution:
    """Solve the reduced standard problem ``red`` (k, k, B) and map the modes back to q."""
    n = m.shape[0]
    B = red.shape[-1]
    lam_r, V_r = _eigh_batch_last(red)
    del red  # destroyed by the solver; its memory can take V below
    # mode-major storage (mode, DOF, batch): the elastic modes are one contiguous block
    V = np.empty((n, n, B))
    if u is not None:
        lam = np.concatenate([np.zeros((1, B)), lam_r], axis=0)
        V[0] = u
        _apply_basis(Q, V_r, V[1:])
    else:
        lam = lam_r
        _apply_basis(Q, V_r, V)
    if normalise_signs:
        V *= dominant_signs(V)[:, None, :]

    def batch_first(x):  # (mode, [DOF,] B) -> (*batch, [DOF,] mode): a view, no copy
        x = x.reshape(x.shape[:-1] + batch)
        if x.ndim == len(batch) + 1:
            return np.moveaxis(x, 0, -1)
        return np.moveaxis(x, (0, 1), (-1, -2))

    return EigenSolution(
        omega2=batch_first(lam),
        weighted=batch_first(V),
        mass_diagonal=np.moveaxis(np.broadcast_to(m, (n, B)).reshape((n,) + batch), 0, -1),
    )


def solve_eigen(M: np.ndarray, K: np.ndarray, rigid: np.ndarray | None = None) -> EigenSolution:
    """Solve K phi = omega^2 M phi for a batch of diagonal-M systems (eq. 17-18).

    The work is done batch last (one contiguous vector per matrix entry), which is how
    :func:`~.model.stiffness_matrix` stores K: the matrices come in without a copy. When
    every point of the batch has the same masses (sweeps of geometry or stiffness), the
    transformation to the reduced standard form is one matrix shared by all points and is
    applied as two GEMMs. :func:`solve_model` goes from the springs instead, without K.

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
    B = int(np.prod(batch, dtype=int))
    Mt = np.moveaxis(M, (-2, -1), (0, 1)).reshape(n, n, B)
    Kt = np.moveaxis(K, (-2, -1), (0, 1)).reshape(n, n, B)
    if any(np.any(Mt[i, j]) for i in range(n) for j in range(n) if i != j):
        raise InvalidInput("solve_eigen needs a diagonal mass matrix (both DDFS models have one)")
    m = _mass_columns(np.array([Mt[i, i] for i in range(n)]).reshape(n, B))
    u, Q, T = _standard_basis(m, rigid)
    return _finish(_congruence(T, Kt), m, u, Q, batch)


def solve_model(inputs: Mapping[str, np.ndarray], model: str = "paper", *,
                normalise_signs: bool = True) -> tuple[EigenSolution, SpringLayout]:
    """Modes of ``model`` straight from its springs and masses (eq. 14, 17-18), for any batch.

    Equal to ``solve_eigen(mass_matrix(inputs), stiffness_matrix(spring_layout(inputs)))``,
    but the reduced stiffness is assembled spring by spring in the reduced coordinates
    (:meth:`~.model.SpringLayout.reduced_stiffness`), so neither M nor K is formed. This is
    what makes a 10^4-point sweep cheap in memory as well as time.

    Parameters
    ----------
    inputs : mapping
        Output of :func:`~.model.model_inputs`.
    model : {"paper", "two_dof"}
    normalise_signs : bool
        Apply :func:`solve_eigen`'s sign convention at every point. A sweep passes False:
        it fixes the signs by continuity along the grid instead.

    Returns
    -------
    EigenSolution, SpringLayout
    """
    check_model(model)
    layout = spring_layout(inputs, model)
    batch = layout.batch_shape
    B = int(np.prod(batch, dtype=int))
    m = _mass_columns(np.stack([np.broadcast_to(x, batch).reshape(B) for x in mass_diagonal(inputs, model)]))
    u, Q, T = _standard_basis(m, rigid_body_vectors(model) if model == "paper" else None)
    return _finish(layout.reduced_stiffness(T), m, u, Q, batch, normalise_signs), layout


def classify_modes(sol: EigenSolution, model: str = "paper") -> np.ndarray:
    """Name each mode in the paper's words by its identity, taken from the kinetic-energy shares.

    A mode's identity is a *role* assigned one-to-one over the modes of one configuration, not
    a label each mode gets on its own and not a place in the order of frequency: at every
    configuration exactly one mode is the pitch mode, the one with the largest pitch share,
    wherever it lies in frequency (:func:`mode_roles`). The kinetic energy of mode r splits
    over the DOFs as v_jr^2 (they sum to 1); the nuts' share is split into a common part
    (y1 + y2, pushing the stage along y) and a differential part (y2 - y1, twisting it) in
    proportion to the squared common and differential amplitudes. With A = y share + common
    nut share, T = theta_gz share + differential nut share and P = theta_gx share:

    - omega^2 ~ 0: ``axial`` (the rigid-body translation, role ``rigid``);
    - the elastic mode with the largest P: ``pitch`` (``pitch and torsion`` when T >= COUPLED_SHARE);
    - of the others, the one with the largest A: ``axial`` (``axial and torsion`` when
      T >= COUPLED_SHARE);
    - the remaining two are the torsion modes: ``low-order torsion`` is the one whose nuts'
      differential motion y2 - y1 goes most with the stage yaw theta_gz (the nuts follow the
      yawing stage), ``high-order torsion`` the other (the nuts twist against the stage on the
      screw springs). The phase, not the energy split, decides: with the rotor inertia reflected
      onto the nut DOFs (263.7 kg against a 13 kg m^2 stage) the nuts carry most of the kinetic
      energy of both torsion modes.

    The ``two_dof`` model has an axial mode (largest A) and one torsion mode, named
    ``low-order torsion``.

    Parameters
    ----------
    sol : EigenSolution
    model : {"paper", "two_dof"}

    Returns
    -------
    numpy.ndarray of str
        Shape ``(*batch, n)``, dtype object (each element one of :data:`MODE_NAMES`).
    """
    return np.asarray(MODE_NAMES, dtype=object)[mode_codes(sol, model)]


def _shares(sol: EigenSolution, model: str) -> dict[str, np.ndarray]:
    """Per mode, batch last (mode, *batch): the axial share A, the torsion share T, the pitch
    share P, and the phase score of the nuts' differential motion against the stage yaw, in
    [-1, 1] (+1: the nuts follow the yaw exactly; 0 for the 2-DOF model, which has no nuts)."""
    v = np.moveaxis(sol.weighted, (-2, -1), (1, 0))  # (mode, DOF, *batch): the solver's storage
    if model == "paper":
        inv_sqrt_m = 1.0 / np.sqrt(np.moveaxis(sol.mass_diagonal, -1, 0)[:2])  # the nuts' (2, *batch)
        phi0, phi1 = v[:, 0] * inv_sqrt_m[0], v[:, 1] * inv_sqrt_m[1]  # the nuts' shape components
        c2 = (phi0 + phi1) ** 2
        d2 = (phi1 - phi0) ** 2
        cd = c2 + d2
        nuts = (v[:, 0] ** 2 + v[:, 1] ** 2) / np.where(cd > 0, cd, 1.0)
        A = v[:, 2] ** 2 + nuts * c2   # y share + common nut share
        nut_diff = nuts * d2
        T = v[:, 3] ** 2 + nut_diff
        P = v[:, 4] ** 2
        # the differential nut amplitude on the kinetic-energy scale, signed: 2 a b / (a^2 + b^2)
        # is the cosine-like agreement of the stage yaw a with it
        diff = np.sqrt(nut_diff) * np.sign(phi1 - phi0)
        both = v[:, 3] ** 2 + nut_diff
        phase = 2.0 * v[:, 3] * diff / np.where(both > 0, both, 1.0)
    else:
        A, T = v[:, 0] ** 2, v[:, 1] ** 2
        P = phase = np.zeros_like(A)
    return {"A": A, "T": T, "P": P, "phase": phase}


def _take_best(score: np.ndarray, free: np.ndarray) -> np.ndarray:
    """One-hot (mode, *batch) of the free mode with the largest score at every point (none
    where no mode is free); ties go to the lower mode."""
    masked = np.where(free, score, -np.inf)
    best = np.argmax(masked, axis=0)
    pick = np.arange(score.shape[0]).reshape((-1,) + (1,) * (score.ndim - 1)) == best[None]
    return pick & free


def mode_roles(sol: EigenSolution, model: str = "paper") -> np.ndarray:
    """The identity of each mode as an index into :data:`MODE_ROLES`, shape ``(*batch, n)``, int8.

    Assigned one-to-one at every configuration (see :func:`classify_modes`): the rigid-body
    mode(s) by their zero eigenvalue, then pitch (largest theta_gx share), then axial (largest
    axial share), then, of the torsion modes left, the low-order one (the nuts' differential
    motion most in phase with the yaw) and the high-order one(s).
    """
    return np.moveaxis(_identify(sol, model)[0], 0, -1)


def mode_codes(sol: EigenSolution, model: str = "paper") -> np.ndarray:
    """:func:`classify_modes` as indices into :data:`MODE_NAMES`, shape ``(*batch, n)``, int8."""
    return np.moveaxis(_identify(sol, model)[1], 0, -1)


def _identify(sol: EigenSolution, model: str) -> tuple[np.ndarray, np.ndarray]:
    """Role and name codes, mode first (mode, *batch), from one evaluation of the shares."""
    check_model(model)
    sh = _shares(sol, model)
    omega2 = np.moveaxis(sol.omega2, -1, 0)
    lam_max = np.max(np.abs(omega2), axis=0)
    role = {name: np.int8(i) for i, name in enumerate(MODE_ROLES)}
    roles = np.full(omega2.shape, role["high-order torsion"], dtype=np.int8)
    rigid = omega2 <= RIGID_EIGENVALUE_RATIO * lam_max
    roles[rigid] = role["rigid"]
    free = ~rigid
    order = (("pitch", sh["P"]), ("axial", sh["A"]), ("low-order torsion", sh["phase"]))
    if model != "paper":
        order = (("axial", sh["A"]), ("low-order torsion", sh["T"]))
    for name, score in order:
        pick = _take_best(score, free)
        roles[pick] = role[name]
        free &= ~pick
    coupled = sh["T"] >= COUPLED_SHARE
    code = {name: np.int8(i) for i, name in enumerate(MODE_NAMES)}
    names = np.select(
        [roles == role["rigid"], (roles == role["pitch"]) & coupled, roles == role["pitch"],
         (roles == role["axial"]) & coupled, roles == role["axial"], roles == role["low-order torsion"]],
        [code["axial"], code["pitch and torsion"], code["pitch"], code["axial and torsion"], code["axial"],
         code["low-order torsion"]],
        default=code["high-order torsion"]).astype(np.int8)
    return roles, names


def role_of_name(name: str, frequency_hz: float | None = None) -> str:
    """The role (:data:`MODE_ROLES`) a mode name of the paper's words stands for: ``"pitch and
    torsion"`` is the pitch mode, ``"axial and torsion"`` the axial one, and ``"axial"`` at 0 Hz
    the rigid-body mode."""
    if name not in MODE_NAMES:
        raise InvalidInput(f"unknown mode name {name!r}; the names are {list(MODE_NAMES)}")
    base = name.replace(" and torsion", "")
    if base == "axial" and frequency_hz is not None and frequency_hz == 0.0:
        return "rigid"
    return base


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
    role : str
        One of :data:`MODE_ROLES`: the mode's identity at this configuration (:func:`mode_roles`).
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
    role: str = ""

    def to_dict(self) -> dict:
        return {"index": self.index, "frequency_hz": self.frequency_hz, "name": self.name, "role": self.role,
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

    def by_role(self, role: str) -> Mode:
        """The mode whose identity is ``role`` (:data:`MODE_ROLES`); each role is held by one mode
        of the 5-DOF model (the 2-DOF model has only an axial and a low-order torsion mode)."""
        found = [m for m in self.modes if m.role == role]
        if not found:
            raise InvalidInput(f"no {role!r} mode in the {self.model} model (roles: {[m.role for m in self.modes]})")
        return found[0]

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
                raise InvalidInput(f"{name} must be finite, got {value!r}")
            overrides[name] = v
    xg = overrides.get("X_g", params.X_g)
    why = x_g_error(xg, params.L)
    if why is not None:
        raise InvalidInput(why)
    sol, layout = solve_model(model_inputs(params, overrides), model)
    role_codes, name_codes = _identify(sol, model)
    names = np.asarray(MODE_NAMES, dtype=object)[name_codes]
    roles = np.asarray(MODE_ROLES, dtype=object)[role_codes]
    freqs = sol.frequencies_hz
    strain = layout.strain_energy(sol.shapes)
    groups = _strain_groups(layout.names)
    out = []
    for r in range(len(dofs)):
        total = float(strain[:, r].sum())
        strain_share = {} if names[r] == "axial" and sol.omega2[r] == 0.0 else {
            g: float(strain[idx, r].sum() / total) for g, idx in groups.items()} if total > 0 else {}
        out.append(Mode(
            index=r, frequency_hz=float(freqs[r]), name=str(names[r]), role=str(roles[r]),
            shape={dof: float(sol.shapes[j, r]) for j, dof in enumerate(dofs)},
            energy_share={dof: float(sol.weighted[j, r] ** 2) for j, dof in enumerate(dofs)},
            strain_share=strain_share,
        ))
    config = {"X_g": float(xg) if model == "paper" else 0.0,
              "Z_g": float(overrides.get("Z_g", params.Z_g)) if model == "paper" else 0.0}
    return ModalResult(model=model, dofs=dofs, configuration=config, frequencies_hz=freqs,
                       shapes=sol.shapes, modes=out)
