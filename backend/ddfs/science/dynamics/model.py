"""Mass and stiffness matrices of the lumped DDFS models, built from the spring layout.

Two models:

``paper``
    The 5-DOF model of the paper, q = [y1, y2, y, theta_gz, theta_gx] (eq. 12, with q3 the
    stage displacement y, as eq. 5 and 14 use it). M is eq. 14. K is *not typed in*: it is
    assembled as K = sum_s k_s b_s b_s^T from the stretch e_s = b_s . q of each spring,

    - screw drive i (stiffness k_ei) between nut i and its attachment point on the stage,
      whose displacement is y - l1 theta_gz + Z_g theta_gx (i = 1) or y + l2 theta_gz +
      Z_g theta_gx (i = 2), eq. 5, so e_1 = y1 - y + l1 theta_gz - Z_g theta_gx ...;
    - four guide slider blocks at y = -a/2 (blocks 1, 3) and +a/2 (blocks 2, 4), each with
      lateral stiffness k_bx acting on x_bi = -/+ (a/2) theta_gz (eq. 8 with x_g = Y_g = 0)
      and vertical stiffness k_bz acting on z_bi = -/+ (a/2) theta_gx (eq. 9).

    With k_e1 = k_e2 this reproduces eq. 15 term by term, with the symmetric
    K45 = K54 = (l2 - l1) Z_g k_e, and the guides give exactly a^2 k_bx and a^2 k_bz
    (4 blocks x (a/2)^2 = a^2), as printed. See docs/paper-notes.md.

``two_dof``
    The paper's "normal 2-DOF model" (eq. 34-35), q = [y, theta_gz]: the nuts are lumped into
    the stage (D = m_y1 + m_y2 + m_s), the centre of gravity is ignored (l1 = l2 = L/2,
    Z_g = 0), and the screws act as springs between the locked motors (ground) and the stage
    at x = -/+ L/2. That gives K_yy = k_e1 + k_e2 (the paper's "k_e" of eq. 34 read as the
    combined screw stiffness) and the rotational stiffness k_d = (L/2)^2 (k_e1 + k_e2) +
    a^2 k_bx; with k_e1 != k_e2 the same layout adds the coupling (L/2)(k_e2 - k_e1).

Every function here is batched: rig quantities may be arrays of any common broadcast shape
(the *batch shape*) and the matrices come back with shape ``(*batch, n, n)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import InvalidInput
from ..rig import MODEL_FIELDS, RigParameters

__all__ = [
    "MODELS",
    "DOFS",
    "SpringLayout",
    "model_inputs",
    "spring_layout",
    "mass_matrix",
    "mass_diagonal",
    "stiffness_matrix",
    "system_matrices",
    "rigid_body_vectors",
    "stiffness_matrix_eq15",
    "check_model",
]

#: DOF names of each model, in the order of q.
DOFS: dict[str, tuple[str, ...]] = {
    "paper": ("y1", "y2", "y", "theta_gz", "theta_gx"),
    "two_dof": ("y", "theta_gz"),
}
MODELS: tuple[str, ...] = tuple(DOFS)


def check_model(model: str) -> tuple[str, ...]:
    """Return the DOF names of ``model`` or raise ``ValueError`` naming the bad value."""
    try:
        return DOFS[model]
    except KeyError:
        raise InvalidInput(f"model must be one of {list(MODELS)}, got {model!r}") from None


def model_inputs(params: RigParameters, overrides: Mapping[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """The numeric rig quantities that enter M and K, as broadcast float arrays.

    Parameters
    ----------
    params : RigParameters
        The rig.
    overrides : mapping of str to array_like, optional
        Replacement values for fields in :data:`ddfs.science.rig.MODEL_FIELDS` (e.g. a grid
        of ``Z_g`` values). All overrides must broadcast to one batch shape.

    Returns
    -------
    dict of str to numpy.ndarray
        ``m_y1 ... Z_g`` broadcast to the batch shape. ``J_gz``/``J_gx`` are the rig's values,
        or eq. 22 evaluated with the (possibly overridden) masses, L and a when the rig
        leaves them unset and they are not overridden. ``m_r1``/``m_r2`` are the drive masses
        reflected onto the nut DOFs under the rig's ``drive_inertia`` reading
        (:meth:`RigParameters.reflected_mass`; 0 for the ``"nut_only"`` reading).
    """
    overrides = dict(overrides or {})
    for name in overrides:
        if name not in MODEL_FIELDS:
            raise InvalidInput(f"cannot override {name!r}; model fields are {list(MODEL_FIELDS)}")
    vals: dict[str, np.ndarray] = {}
    for name in MODEL_FIELDS:
        if name in overrides:
            vals[name] = np.asarray(overrides[name], dtype=float)
        elif name in ("m_r1", "m_r2"):
            vals[name] = np.asarray(params.reflected_mass("y" + name[-1]), dtype=float)
        elif name not in ("J_gz", "J_gx"):
            vals[name] = np.asarray(getattr(params, name), dtype=float)
    total = vals["m_y1"] + vals["m_y2"] + vals["m_s"]
    if "J_gz" not in vals:
        vals["J_gz"] = np.asarray(params.J_gz, dtype=float) if params.J_gz is not None else total * vals["L"] ** 2 / 12.0
    if "J_gx" not in vals:
        vals["J_gx"] = np.asarray(params.J_gx, dtype=float) if params.J_gx is not None else total * vals["a"] ** 2 / 12.0
    arrays = np.broadcast_arrays(*(vals[n] for n in MODEL_FIELDS))
    return {n: np.asarray(a, dtype=float) for n, a in zip(MODEL_FIELDS, arrays)}


def lean(x: np.ndarray) -> np.ndarray:
    """``x`` itself, or its single value as a 0-d array when it is a broadcast scalar.

    :func:`model_inputs` broadcasts every quantity to the batch shape; in a sweep most of
    them are one value seen through zero strides. Arithmetic on that value instead of on
    the broadcast view keeps the assembly of K to the few quantities that really vary.
    """
    x = np.asarray(x)
    if x.ndim and x.size and not any(x.strides):
        return x.reshape(-1)[:1].reshape(())
    return x


@dataclass(frozen=True)
class SpringLayout:
    """The springs of a model and how each one is stretched by q.

    Each spring is held sparsely, as its stiffness and the few DOFs its stretch depends on
    (a guide block moves with one rotation only); the dense arrays are derived on demand.

    Attributes
    ----------
    names : tuple of str
        Spring names (``"screw_1"``, ``"guide_x_1"`` ...), length n_s.
    n_dof : int
    springs : tuple of (numpy.ndarray, dict of int to array_like)
        Per spring: its stiffness (N/m, batch shape) and the non-zero stretch coefficients
        {DOF index: d e_s / d q_j} (scalars or batch-shaped arrays).
    batch_shape : tuple of int
    """

    names: tuple[str, ...]
    n_dof: int
    springs: tuple[tuple[np.ndarray, dict[int, np.ndarray | float]], ...]
    batch_shape: tuple[int, ...]

    @functools.cached_property
    def stiffness(self) -> np.ndarray:
        """Shape ``(*batch, n_s)``, N/m."""
        return np.stack([np.broadcast_to(k, self.batch_shape) for k, _ in self.springs], axis=-1)

    @functools.cached_property
    def gradient(self) -> np.ndarray:
        """Shape ``(*batch, n_s, n_dof)``: stretch e_s = gradient[s] . q (m per unit q)."""
        g = np.zeros(self.batch_shape + (len(self.springs), self.n_dof))
        for s, (_, coef) in enumerate(self.springs):
            for j, c in coef.items():
                g[..., s, j] = c
        return g

    def reduced_stiffness(self, T: np.ndarray) -> np.ndarray:
        """T^T K T assembled spring by spring, without forming K: sum_s k_s c_s c_s^T, c_s = T^T b_s.

        Parameters
        ----------
        T : numpy.ndarray
            Basis of the coordinates to reduce to, q = T x: shape (n_dof, k), shared by the
            whole batch, or (n_dof, k, B) per point (B = prod(batch_shape)).

        Returns
        -------
        numpy.ndarray
            Shape ``(k, k, B)``, batch last, symmetric. Terms equal at every point (a guide
            spring acting through a fixed lever) are summed once as a k x k matrix.
        """
        n, k = T.shape[:2]
        B = int(np.prod(self.batch_shape, dtype=int))

        def flat(x):
            return x if np.ndim(x) == 0 else np.reshape(x, -1)

        def is_zero(x):  # a basis entry or stretch that is exactly 0 at every point
            return np.ndim(x) == 0 and x == 0

        red = np.zeros((k, k, B))
        fixed = np.zeros((k, k))
        for stiffness, coef in self.springs:
            ks = flat(stiffness)
            terms = [(T[j], flat(b)) for j, b in coef.items()]  # T[j]: (k,) or (k, B)
            # stretch per unit x_i; a shared basis is mostly zeros (the identity, for K itself)
            c = [sum((Tj[i] * b for Tj, b in terms if not is_zero(Tj[i])), 0.0) for i in range(k)]
            for i in range(k):
                if is_zero(c[i]):
                    continue
                kci = ks * c[i]
                for j in range(i + 1):
                    if is_zero(c[j]):
                        continue
                    term = kci * c[j]
                    if np.ndim(term) == 0:
                        fixed[i, j] += term
                    else:
                        red[i, j] += term
        for i in range(k):
            for j in range(i + 1):
                red[i, j] += fixed[i, j]
                if j < i:
                    red[j, i] = red[i, j]
        return red

    def strain_energy(self, shapes: np.ndarray) -> np.ndarray:
        """Strain energy of each spring, 0.5 k_s e_s^2, for shapes of shape ``(*batch, n_dof, n_modes)``.

        Returns shape ``(*batch, n_s, n_modes)`` in J per unit modal amplitude squared.
        """
        stretch = self.gradient @ shapes
        return 0.5 * self.stiffness[..., :, None] * stretch**2


def spring_layout(inputs: Mapping[str, np.ndarray], model: str = "paper") -> SpringLayout:
    """Springs of ``model`` with their stretch written in terms of q.

    Parameters
    ----------
    inputs : mapping
        Output of :func:`model_inputs`.
    model : {"paper", "two_dof"}

    Returns
    -------
    SpringLayout
    """
    dofs = check_model(model)
    batch_shape = np.shape(inputs["L"])
    inputs = {name: lean(value) for name, value in inputs.items()}
    L, a = inputs["L"], inputs["a"]
    half_a = a / 2.0
    if model == "paper":
        l1 = L / 2.0 - inputs["X_g"]
        l2 = L / 2.0 + inputs["X_g"]
        Z = inputs["Z_g"]
        rows = [
            # eq. 1 and 5: stretch of screw i = nut displacement - attachment displacement
            ("screw_1", inputs["k_e1"], {0: 1.0, 2: -1.0, 3: l1, 4: -Z}),
            ("screw_2", inputs["k_e2"], {1: 1.0, 2: -1.0, 3: -l2, 4: -Z}),
        ]
        # eq. 8 (x_g = 0: the stage has no x DOF; Y_g = 0 as the paper assumes) and eq. 9.
        # Block j sits at y_j = -a/2 (j = 1, 3) or +a/2 (j = 2, 4); a rotation theta_gz moves
        # it by -y_j theta_gz along x, a rotation theta_gx by +y_j theta_gx along z.
        for j, sign in ((1, 1.0), (2, -1.0), (3, 1.0), (4, -1.0)):
            rows.append((f"guide_x_{j}", inputs["k_bx"], {3: sign * half_a}))
        for j, sign in ((1, -1.0), (2, 1.0), (3, -1.0), (4, 1.0)):
            rows.append((f"guide_z_{j}", inputs["k_bz"], {4: sign * half_a}))
    else:
        half_L = L / 2.0
        rows = [
            # locked motor (ground) to the stage point at x = -/+ L/2 (eq. 34)
            ("screw_1", inputs["k_e1"], {0: 1.0, 1: -half_L}),
            ("screw_2", inputs["k_e2"], {0: 1.0, 1: half_L}),
        ]
        for j, sign in ((1, 1.0), (2, -1.0), (3, 1.0), (4, -1.0)):
            rows.append((f"guide_x_{j}", inputs["k_bx"], {1: sign * half_a}))
    return SpringLayout(names=tuple(r[0] for r in rows), n_dof=len(dofs),
                        springs=tuple((r[1], r[2]) for r in rows), batch_shape=batch_shape)


def mass_matrix(inputs: Mapping[str, np.ndarray], model: str = "paper") -> np.ndarray:
    """Mass matrix, shape ``(*batch, n, n)``: eq. 14 (``paper``) or diag(D, J_gz) (``two_dof``, eq. 35).

    In the paper model the nut DOFs carry m_yi + m_ri, the reflected drive mass of the rig's
    ``drive_inertia`` reading (0 in the ``"nut_only"`` reading, which is eq. 14 as printed).

    Like :func:`stiffness_matrix`, a batch-first view of batch-last storage.
    """
    diag = mass_diagonal(inputs, model)
    n = len(diag)
    M = np.zeros((n, n) + np.shape(inputs["L"]))
    for i, d in enumerate(diag):
        M[i, i] = d
    return np.moveaxis(M, (0, 1), (-2, -1))


def mass_diagonal(inputs: Mapping[str, np.ndarray], model: str = "paper") -> list[np.ndarray]:
    """The diagonal of :func:`mass_matrix`, one array per DOF (broadcast scalars kept lean)."""
    check_model(model)
    if model == "paper":
        diag = [inputs["m_y1"] + inputs["m_r1"], inputs["m_y2"] + inputs["m_r2"], inputs["m_s"],
                inputs["J_gz"], inputs["J_gx"]]
    else:
        # eq. 35's D = m_y1 + m_y2 + m_s: the 2-DOF model locks the motors (ground), so the
        # rotors do not move with the stage and add nothing.
        diag = [inputs["m_y1"] + inputs["m_y2"] + inputs["m_s"], inputs["J_gz"]]
    return [lean(d) for d in diag]


def stiffness_matrix(layout: SpringLayout) -> np.ndarray:
    """K = sum_s k_s b_s b_s^T (the Hessian of eq. 10's strain energy), shape ``(*batch, n, n)``.

    :meth:`SpringLayout.reduced_stiffness` in the identity basis: accumulated spring by
    spring over the non-zero stretch entries only, into batch-last storage (one contiguous
    vector per entry). The result is a view of that storage with the batch axes first;
    :func:`~.modal.solve_eigen` takes it back without copying.
    """
    n = layout.n_dof
    K = layout.reduced_stiffness(np.eye(n)).reshape((n, n) + layout.batch_shape)
    return np.moveaxis(K, (0, 1), (-2, -1))


def system_matrices(params: RigParameters, *, model: str = "paper",
                    overrides: Mapping[str, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """M and K of ``model`` for ``params`` (with optional batched ``overrides``).

    Returns
    -------
    M, K : numpy.ndarray
        Shape ``(*batch, n, n)``; SI units (kg, kg m^2; N/m, N m/rad, N/rad).
    """
    inputs = model_inputs(params, overrides)
    return mass_matrix(inputs, model), stiffness_matrix(spring_layout(inputs, model))


def rigid_body_vectors(model: str, n_batch_dims: int = 0) -> np.ndarray:
    """Known zero-stiffness directions of ``model``, shape ``(n, n_rigid)``.

    ``paper``: [1, 1, 1, 0, 0] (nuts and stage translate together: no spring is stretched,
    since no spring ties y to the ground). ``two_dof``: none (the motors are locked).
    """
    check_model(model)
    if model == "paper":
        return np.array([[1.0], [1.0], [1.0], [0.0], [0.0]])
    return np.zeros((2, 0))


def stiffness_matrix_eq15(params: RigParameters, *, symmetric: bool = True,
                          X_g: float | None = None, Z_g: float | None = None) -> np.ndarray:
    """Eq. 15 typed as printed, for comparison with the layout-derived K only.

    Parameters
    ----------
    params : RigParameters
        Must have k_e1 == k_e2 (eq. 15 has a single k_e).
    symmetric : bool
        True: K45 = K54 = (l2 - l1) Z_g k_e (the correction). False: K45 = (l1 - l2) Z_g k_e as
        printed, which makes K non-symmetric.

    Returns
    -------
    numpy.ndarray
        Shape (5, 5).
    """
    if params.k_e1 != params.k_e2:
        raise InvalidInput(f"eq. 15 has one k_e; got k_e1={params.k_e1!r} != k_e2={params.k_e2!r}")
    k, kbx, kbz, a = params.k_e1, params.k_bx, params.k_bz, params.a
    Xg = params.X_g if X_g is None else X_g
    Z = params.Z_g if Z_g is None else Z_g
    l1, l2 = params.L / 2 - Xg, params.L / 2 + Xg
    k45 = (l2 - l1) * Z * k if symmetric else (l1 - l2) * Z * k
    return np.array([
        [k, 0.0, -k, l1 * k, -Z * k],
        [0.0, k, -k, -l2 * k, -Z * k],
        [-k, -k, 2 * k, (l2 - l1) * k, 2 * Z * k],
        [l1 * k, -l2 * k, (l2 - l1) * k, (l1**2 + l2**2) * k + a**2 * kbx, k45],
        [-Z * k, -Z * k, 2 * Z * k, (l2 - l1) * Z * k, 2 * Z**2 * k + a**2 * kbz],
    ])
