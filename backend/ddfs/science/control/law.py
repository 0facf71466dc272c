"""A discrete control law in the one shape the compiled loop runs.

Every controller of :mod:`.controllers` is written as affine expressions of its own state
xi, the measurement z (:data:`.plant.SENSORS`) and the reference vector r
(:data:`.trajectory.REFERENCE_ROWS`), plus two nonlinear terms:

    xi[k+1] = Ac xi + Bz z + Br r                    (velocity filters, integrators)
    F       = Cc xi + Dz z + Dr r                    (linear part, N per axis)
            + Gs sw(S / phi),  S = Cs xi + Ds z + Dsr r     (switching term, eq. 28)
            + F_hat(v_hat),   v_hat = Cf xi + Df z + Dfr r   (friction compensation, eq. 26's F)

with sw = tanh (boundary layer), sign, or absent. :class:`LawBuilder` assembles these
matrices from readable expressions (``e_v = v_cmd - v_enc``), so that a controller is a few
lines of algebra and the loop never changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInput
from .plant import FrictionTable

__all__ = ["Affine", "LawBuilder", "ControlLaw", "SWITCHING", "stack"]

#: Switching functions of the sliding-mode term, by code passed to the loop.
SWITCHING = {"none": 0, "tanh": 1, "sign": 2}


@dataclass(frozen=True)
class Affine:
    """Rows X xi + Z z + R r (shapes (k, n_xi), (k, n_z), (k, n_r))."""

    X: np.ndarray
    Z: np.ndarray
    R: np.ndarray

    # numpy defers ``matrix @ affine`` and ``scalar * affine`` to the methods below
    __array_ufunc__ = None

    def __add__(self, other: "Affine") -> "Affine":
        return Affine(self.X + other.X, self.Z + other.Z, self.R + other.R)

    def __sub__(self, other: "Affine") -> "Affine":
        return Affine(self.X - other.X, self.Z - other.Z, self.R - other.R)

    def __neg__(self) -> "Affine":
        return Affine(-self.X, -self.Z, -self.R)

    def __rmatmul__(self, G) -> "Affine":
        G = np.atleast_2d(np.asarray(G, dtype=float))
        return Affine(G @ self.X, G @ self.Z, G @ self.R)

    def __mul__(self, scale) -> "Affine":
        """Row-wise scaling by a scalar or a vector of length k."""
        s = np.asarray(scale, dtype=float).reshape(-1, 1) if np.ndim(scale) else float(scale)
        return Affine(self.X * s, self.Z * s, self.R * s)

    __rmul__ = __mul__

    def rows(self, idx) -> "Affine":
        return Affine(self.X[idx], self.Z[idx], self.R[idx])

    @property
    def n_rows(self) -> int:
        return self.X.shape[0]


def stack(*parts: Affine) -> Affine:
    """The rows of ``parts`` one under the other."""
    return Affine(np.vstack([p.X for p in parts]), np.vstack([p.Z for p in parts]), np.vstack([p.R for p in parts]))


@dataclass(frozen=True)
class ControlLaw:
    """The matrices of one controller (module docstring); shapes use n_xi, n_z = 5, n_r = 8, n_s."""

    name: str
    gains: dict
    dt: float
    Ac: np.ndarray
    Bz: np.ndarray
    Br: np.ndarray
    Cc: np.ndarray
    Dz: np.ndarray
    Dr: np.ndarray
    Cs: np.ndarray
    Ds: np.ndarray
    Dsr: np.ndarray
    Gs: np.ndarray
    phi: np.ndarray
    switching: str
    Cf: np.ndarray
    Df: np.ndarray
    Dfr: np.ndarray
    friction_hat: FrictionTable | None  # the controller's model of the friction (eq. 26's F)
    init_Z: np.ndarray
    init_R: np.ndarray
    state_names: tuple[str, ...] = ()
    sliding_names: tuple[str, ...] = ()
    notes: dict = field(default_factory=dict)

    @property
    def n_state(self) -> int:
        return self.Ac.shape[0]

    @property
    def n_sliding(self) -> int:
        return self.Cs.shape[0]

    def initial_state(self, z0: np.ndarray, r0: np.ndarray) -> np.ndarray:
        """xi at the first step: filters primed with the first measurement (no start-up spike)."""
        return self.init_Z @ z0 + self.init_R @ r0


class LawBuilder:
    """Assemble a :class:`ControlLaw` from named state blocks and affine expressions.

    Parameters
    ----------
    states : dict of str to int
        Block name -> size, in state order.
    dt : float
        Control period, s.
    n_z, n_r : int
        Sizes of the measurement and reference vectors.
    """

    def __init__(self, states: dict[str, int], dt: float, n_z: int = 5, n_r: int = 8):
        self.dt = float(dt)
        self.n_z, self.n_r = n_z, n_r
        self.slices: dict[str, slice] = {}
        start = 0
        for name, size in states.items():
            self.slices[name] = slice(start, start + size)
            start += size
        self.n_xi = start
        self._next: dict[str, Affine] = {}
        self._init: dict[str, Affine] = {}

    def zero(self, k: int) -> Affine:
        return Affine(np.zeros((k, self.n_xi)), np.zeros((k, self.n_z)), np.zeros((k, self.n_r)))

    def state(self, name: str) -> Affine:
        sl = self.slices[name]
        out = self.zero(sl.stop - sl.start)
        out.X[:, sl] = np.eye(sl.stop - sl.start)
        return out

    def z(self, P) -> Affine:
        P = np.atleast_2d(np.asarray(P, dtype=float))
        out = self.zero(P.shape[0])
        out.Z[:] = P
        return out

    def r(self, Rm) -> Affine:
        Rm = np.atleast_2d(np.asarray(Rm, dtype=float))
        out = self.zero(Rm.shape[0])
        out.R[:] = Rm
        return out

    def ref(self, *rows: int) -> Affine:
        """Reference rows by index of :data:`~.trajectory.REFERENCE_ROWS`."""
        Rm = np.zeros((len(rows), self.n_r))
        for i, j in enumerate(rows):
            Rm[i, j] = 1.0
        return self.r(Rm)

    def velocity(self, block: str, c: Affine, cutoff_hz: float) -> Affine:
        """Filtered backward difference of measured coordinates ``c`` (state blocks
        ``block + '_prev'`` and ``block + '_v'``):

            v[k] = a v[k-1] + (1 - a) (c[k] - c[k-1]) / dt,   a = exp(-2 pi f_c dt).
        """
        a = float(np.exp(-2.0 * np.pi * cutoff_hz * self.dt))
        prev, v_state = self.state(block + "_prev"), self.state(block + "_v")
        v = a * v_state + ((1.0 - a) / self.dt) * (c - prev)
        self._next[block + "_prev"] = c
        self._next[block + "_v"] = v
        self._init[block + "_prev"] = c
        return v

    def integral(self, block: str, e: Affine) -> Affine:
        """Running integral I[k] = I[k-1] + dt e[k] (rectangle rule, includes the current sample)."""
        value = self.state(block) + self.dt * e
        self._next[block] = value
        return value

    def build(self, name: str, gains: dict, force: Affine, *, sliding: Affine | None = None, Gs=None, phi=None,
              switching: str = "none", friction_velocity: Affine | None = None, friction_hat=None,
              sliding_names: tuple[str, ...] = (), notes: dict | None = None) -> ControlLaw:
        if switching not in SWITCHING:
            raise InvalidInput(f"switching must be one of {list(SWITCHING)}, got {switching!r}")
        missing = [b for b in self.slices if b not in self._next]
        if missing:
            raise InvalidInput(f"state blocks without an update: {missing}")
        n = self.n_xi
        Ac, Bz, Br = np.zeros((n, n)), np.zeros((n, self.n_z)), np.zeros((n, self.n_r))
        init_Z, init_R = np.zeros((n, self.n_z)), np.zeros((n, self.n_r))
        for block, expr in self._next.items():
            sl = self.slices[block]
            Ac[sl], Bz[sl], Br[sl] = expr.X, expr.Z, expr.R
            if block in self._init:
                if np.any(self._init[block].X):
                    raise InvalidInput(f"state block {block!r} must be primed from z and r only")
                init_Z[sl], init_R[sl] = self._init[block].Z, self._init[block].R
        sliding = sliding if sliding is not None else self.zero(0)
        ns = sliding.n_rows
        Gs = np.zeros((2, ns)) if Gs is None else np.asarray(Gs, dtype=float)
        phi = np.ones(ns) if phi is None else np.asarray(phi, dtype=float)
        fv = friction_velocity if friction_velocity is not None else self.zero(2)
        names = tuple(f"{b}[{i}]" for b, sl in self.slices.items() for i in range(sl.stop - sl.start))
        return ControlLaw(name=name, gains=dict(gains), dt=self.dt, Ac=Ac, Bz=Bz, Br=Br, Cc=force.X, Dz=force.Z,
                          Dr=force.R, Cs=sliding.X, Ds=sliding.Z, Dsr=sliding.R, Gs=Gs, phi=phi, switching=switching,
                          Cf=fv.X, Df=fv.Z, Dfr=fv.R,
                          friction_hat=friction_hat,
                          init_Z=init_Z, init_R=init_R, state_names=names, sliding_names=tuple(sliding_names),
                          notes=dict(notes or {}))
