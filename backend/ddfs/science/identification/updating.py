"""Model updating: fit rig parameters so the 5-DOF model's frequencies match measured ones.

Bounded nonlinear least squares (``scipy.optimize.least_squares``, trust-region reflective)
in log-parameter space, so that stiffnesses spanning decades are scaled alike and stay
positive, on the relative frequency residuals (f_model - f_measured) / f_measured of every
paired elastic mode in every configuration (Z_g, X_g). Several starts (the given values and
log-uniform draws inside the bounds) guard against local minima and reveal when several
parameter sets fit equally well.

Pairing of measured with model modes, re-done at every evaluation:

1. by MAC when every elastic measured mode of a configuration has a shape (over DOFs or
   corner directions such as ``"c1.z"``), as the optimal one-to-one assignment;
2. else by name when every measured mode is named and the model has a mode of each name;
3. else by order of frequency among the elastic modes.

A measured 0 Hz mode is paired with the rigid-body mode and kept out of the residuals (a
relative error of a zero frequency is undefined).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares, linear_sum_assignment

from ..dynamics.kinematics import location_vector
from ..dynamics.modal import classify_modes, solve_model
from ..dynamics.model import check_model, model_inputs
from ..rig import RigParameters

__all__ = ["FITTABLE", "TargetMode", "Target", "UpdateResult", "update_model"]

#: Rig fields that model updating may adjust (positive physical quantities).
FITTABLE = ("m_y1", "m_y2", "m_s", "J_gz", "J_gx", "k_e1", "k_e2", "k_bx", "k_bz")

#: Singular values of the log-space Jacobian below this fraction of the largest mark a
#: parameter combination the data cannot determine.
UNIDENTIFIABLE_RATIO = 1e-6

#: Two solutions differ when some parameter differs by more than this in log (about 1 %).
_DISTINCT_LOG = 0.01

#: Default search box: this factor either side of the starting value. A decade keeps random
#: starts in the basins of plausible mode assignments; in tests a factor 1000 let 6 of 12
#: noise-free fits end in a wrong assignment (yaw and pitch swapped) with 12 starts.
DEFAULT_BOUND_FACTOR = 10.0


@dataclass(frozen=True)
class TargetMode:
    """One measured mode: frequency (Hz), optional name and optional shape.

    ``shape`` maps DOF names (``"y1"``, ``"theta_gz"``) or corner directions (``"c1.z"``) to
    real amplitudes (any scaling).
    """

    frequency_hz: float
    name: str | None = None
    shape: Mapping[str, float] | None = None

    def __post_init__(self):
        if not (np.isfinite(self.frequency_hz) and self.frequency_hz >= 0):
            raise ValueError(f"frequency_hz must be finite and >= 0 Hz, got {self.frequency_hz!r}")


@dataclass(frozen=True)
class Target:
    """Measured modes of one configuration; ``Z_g``/``X_g`` None means the rig's values (m)."""

    modes: tuple[TargetMode, ...]
    Z_g: float | None = None
    X_g: float | None = None
    label: str | None = None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Target":
        modes = tuple(m if isinstance(m, TargetMode) else TargetMode(
            float(m["frequency_hz"]), m.get("name"), m.get("shape")) for m in data["modes"])
        return cls(modes=modes, Z_g=data.get("Z_g"), X_g=data.get("X_g"), label=data.get("label"))


@dataclass(frozen=True)
class UpdateResult:
    """Outcome of :func:`update_model`.

    Attributes
    ----------
    parameters : dict of str to float
        Fitted values (SI).
    initial : dict of str to float
        Values before updating.
    updated : RigParameters
        The rig with the fitted values (a new object; the input is untouched).
    before, after : list of dict
        ``{"configuration", "mode", "name", "model_name", "model_hz", "measured_hz",
        "relative_error"}`` per paired measured mode; relative error |model - measured| /
        measured (None for 0 Hz).
    uncertainty : dict
        Per parameter: ``stderr`` (SI, from the Jacobian and the residual variance; None when
        there are no more residuals than parameters) and ``relative_per_percent`` (relative
        change of the parameter caused by a 1 % error in the frequencies, from (J^T J)^-1).
    unidentifiable : list of dict
        ``{"parameter", "reason"}`` for parameters the data cannot determine.
    cost : float
        0.5 * sum of squared relative residuals at the solution.
    alternatives : list of dict
        Other distinct solutions found by the starts with a cost as low (within 1e-6
        relative + 1e-12): when not empty the frequencies alone do not pin the parameters.
    pairing : list of str
        Pairing method used per configuration at the solution ("mac", "name", "order").
    n_starts : int
    """

    parameters: dict[str, float]
    initial: dict[str, float]
    updated: RigParameters
    before: list[dict]
    after: list[dict]
    uncertainty: dict[str, dict]
    unidentifiable: list[dict]
    cost: float
    alternatives: list[dict] = field(default_factory=list)
    pairing: list[str] = field(default_factory=list)
    n_starts: int = 1

    def to_dict(self) -> dict:
        return {
            "parameters": dict(self.parameters), "initial": dict(self.initial),
            "updated": self.updated.to_dict(), "before": self.before, "after": self.after,
            "uncertainty": self.uncertainty, "unidentifiable": self.unidentifiable,
            "cost": self.cost, "alternatives": self.alternatives, "pairing": list(self.pairing),
            "n_starts": self.n_starts,
        }


class _Problem:
    """Model frequencies and pairing for all configurations at once."""

    def __init__(self, params: RigParameters, targets: Sequence[Target], names: Sequence[str], model: str):
        self.params, self.targets, self.names, self.model = params, list(targets), list(names), model
        self.dofs = check_model(model)
        self.Z = np.array([params.Z_g if t.Z_g is None else float(t.Z_g) for t in targets])
        self.X = np.array([params.X_g if t.X_g is None else float(t.X_g) for t in targets])
        self.measured = [np.array([m.frequency_hz for m in t.modes]) for t in targets]
        # location vectors for measured shapes (geometry is not fitted, so computed once)
        self.shape_rows: list[list[tuple[np.ndarray, np.ndarray] | None]] = []
        for c, t in enumerate(targets):
            rows = []
            for m in t.modes:
                if m.shape:
                    keys = list(m.shape)
                    B = np.array([location_vector(params, k, model=model, X_g=self.X[c], Z_g=self.Z[c]) for k in keys])
                    rows.append((B, np.array([float(m.shape[k]) for k in keys])))
                else:
                    rows.append(None)
            self.shape_rows.append(rows)

    def solve(self, values: np.ndarray):
        overrides = {"Z_g": self.Z, "X_g": self.X}
        overrides.update({n: np.full(self.Z.shape, v) for n, v in zip(self.names, values)})
        sol, _ = solve_model(model_inputs(self.params, overrides), self.model)
        return sol.frequencies_hz, classify_modes(sol, self.model), sol.shapes, sol.omega2

    def pair(self, c: int, freqs, names, shapes, omega2) -> tuple[list[int], str]:
        """Model mode index for each measured mode of configuration c, and the method used."""
        target = self.targets[c]
        rigid = [j for j in range(len(freqs)) if omega2[j] == 0.0 or freqs[j] < 1e-6 * freqs.max()]
        elastic = [j for j in range(len(freqs)) if j not in rigid]
        meas = self.measured[c]
        zero_t = [i for i in range(len(meas)) if meas[i] == 0.0]
        el_t = [i for i in range(len(meas)) if meas[i] > 0.0]
        out = [-1] * len(meas)
        for i, j in zip(zero_t, rigid):
            out[i] = j
        if len(el_t) > len(elastic):
            raise ValueError(f"configuration {c} has {len(el_t)} elastic measured modes but the model has only {len(elastic)}")
        rows = self.shape_rows[c]
        if el_t and all(rows[i] is not None for i in el_t):
            S = np.zeros((len(el_t), len(elastic)))
            for a, i in enumerate(el_t):
                B, v = rows[i]
                model_vals = B @ shapes[:, elastic]
                num = (v @ model_vals) ** 2
                den = (v @ v) * np.sum(model_vals**2, axis=0)
                S[a] = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
            ri, ci = linear_sum_assignment(-S)
            for a, b in zip(ri, ci):
                out[el_t[a]] = elastic[b]
            return out, "mac"
        tnames = [target.modes[i].name for i in el_t]
        if el_t and all(tnames):
            pool = {}
            for j in elastic:
                pool.setdefault(str(names[j]), []).append(j)
            need = {}
            for n in tnames:
                need[n] = need.get(n, 0) + 1
            if all(len(pool.get(n, [])) >= k for n, k in need.items()):
                taken = {n: 0 for n in need}
                for i in sorted(el_t, key=lambda i: meas[i]):
                    n = target.modes[i].name
                    out[i] = pool[n][taken[n]]
                    taken[n] += 1
                return out, "name"
        for i, j in zip(sorted(el_t, key=lambda i: meas[i]), elastic):
            out[i] = j
        return out, "order"

    def evaluate(self, values: np.ndarray):
        freqs, names, shapes, omega2 = self.solve(values)
        res, tables, methods = [], [], []
        for c, target in enumerate(self.targets):
            idx, method = self.pair(c, freqs[c], names[c], shapes[c], omega2[c])
            methods.append(method)
            for i, j in enumerate(idx):
                fm, f = float(freqs[c, j]), float(self.measured[c][i])
                if f > 0:
                    res.append((fm - f) / f)
                tables.append({
                    "configuration": {"label": target.label, "Z_g": float(self.Z[c]), "X_g": float(self.X[c])},
                    "mode": i, "name": target.modes[i].name, "model_name": str(names[c, j]),
                    "model_hz": fm, "measured_hz": f,
                    "relative_error": abs(fm - f) / f if f > 0 else None,
                })
        return np.array(res), tables, methods

    def residuals(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(np.exp(x))[0]


def _name_agreement(table: list[dict]) -> int:
    return sum(1 for row in table if row["name"] is not None and row["name"] == row["model_name"])


def update_model(params: RigParameters, targets: Sequence[Target], *,
                 parameters: Sequence[str] = ("k_e1", "k_e2", "k_bx", "k_bz"),
                 bounds: Mapping[str, tuple[float, float]] | None = None,
                 n_starts: int = 12, rng: np.random.Generator | None = None,
                 model: str = "paper") -> UpdateResult:
    """Fit ``parameters`` of ``params`` to measured natural frequencies.

    Parameters
    ----------
    params : RigParameters
        Starting rig; its values of ``parameters`` are the first start.
    targets : sequence of Target
        Measured modes at one or several (Z_g, X_g) configurations.
    parameters : sequence of str
        Fields to fit, from :data:`FITTABLE` (default the four stiffnesses).
    bounds : mapping of str to (low, high), optional
        SI bounds per parameter; default :data:`DEFAULT_BOUND_FACTOR` (10) either side of the starting value.
    n_starts : int
        Number of local fits (>= 1): from the given values, then from log-uniform draws inside
        the bounds.
    rng : numpy.random.Generator, optional
        Source of the random starts; default ``numpy.random.default_rng(0)`` (reproducible).
    model : {"paper", "two_dof"}

    Returns
    -------
    UpdateResult
        Among the starts with the lowest cost, the one whose model mode names agree best with
        the measured names is kept; the others are listed in ``alternatives``.
    """
    names = list(parameters)
    if not names:
        raise ValueError("parameters must name at least one field to fit")
    for n in names:
        if n not in FITTABLE:
            raise ValueError(f"cannot fit {n!r}; fittable fields are {list(FITTABLE)}")
    if len(set(names)) != len(names):
        raise ValueError(f"parameters must be distinct, got {names}")
    targets = [t if isinstance(t, Target) else Target.from_dict(t) for t in targets]
    if not targets or not any(m.frequency_hz > 0 for t in targets for m in t.modes):
        raise ValueError("targets must hold at least one measured mode with frequency > 0 Hz")
    if n_starts < 1:
        raise ValueError(f"n_starts must be >= 1, got {n_starts!r}")
    for t in targets:
        xg = params.X_g if t.X_g is None else t.X_g
        if abs(xg) > params.L / 2:
            raise ValueError(f"target {t.label!r}: |X_g| must be <= L/2 = {params.L / 2!r} m, got {xg!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    p0 = np.array([params.J_gz_effective if n == "J_gz" else params.J_gx_effective if n == "J_gx"
                   else float(getattr(params, n)) for n in names])
    lo = np.array([(bounds or {}).get(n, (v / DEFAULT_BOUND_FACTOR, v * DEFAULT_BOUND_FACTOR))[0] for n, v in zip(names, p0)], dtype=float)
    hi = np.array([(bounds or {}).get(n, (v / DEFAULT_BOUND_FACTOR, v * DEFAULT_BOUND_FACTOR))[1] for n, v in zip(names, p0)], dtype=float)
    if np.any(lo <= 0) or np.any(hi <= lo):
        raise ValueError(f"bounds must satisfy 0 < low < high, got {dict(zip(names, zip(lo, hi)))}")
    x_lo, x_hi = np.log(lo), np.log(hi)
    problem = _Problem(params, targets, names, model)

    # Plain log-uniform starts. (Screening random points by their cost before the local fits
    # was tried and is worse: the frequency-only cost has one basin per assignment of model to
    # measured modes, and points near a wrong assignment often score best.)
    starts = [np.clip(np.log(p0), x_lo, x_hi)]
    starts += list(rng.uniform(x_lo, x_hi, size=(n_starts - 1, len(names))))
    runs = []
    for x0 in starts:
        r = least_squares(problem.residuals, x0, bounds=(x_lo, x_hi), method="trf",
                          x_scale=1.0, xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400)
        _, table, _ = problem.evaluate(np.exp(r.x))
        runs.append((float(r.cost), r, _name_agreement(table)))
    best_cost = min(c for c, _, _ in runs)
    tol = 1e-12 + 1e-6 * best_cost
    tied = [run for run in runs if run[0] <= best_cost + max(tol, 1e-3 * best_cost)]
    tied.sort(key=lambda run: (-run[2], run[0]))
    chosen = tied[0]
    alternatives = []
    for cost, r, agree in sorted(runs, key=lambda run: run[0]):
        if cost <= best_cost + max(tol, 1e-3 * best_cost) and np.max(np.abs(r.x - chosen[1].x)) > _DISTINCT_LOG:
            if all(np.max(np.abs(r.x - np.log([a["parameters"][n] for n in names]))) > _DISTINCT_LOG for a in alternatives):
                alternatives.append({"parameters": dict(zip(names, np.exp(r.x).tolist())), "cost": cost,
                                     "name_agreement": agree})
    r = chosen[1]
    fitted = np.exp(r.x)
    _, before, _ = problem.evaluate(p0)
    resid, after, methods = problem.evaluate(fitted)

    J = np.asarray(r.jac, dtype=float)
    m, n = J.shape
    uncertainty: dict[str, dict] = {}
    unidentifiable: list[dict] = []
    U, s, Vt = np.linalg.svd(J, full_matrices=False) if m else (None, np.zeros(0), np.zeros((0, n)))
    s_full = np.zeros(n)
    s_full[: len(s)] = s
    smax = s_full.max() if s_full.size else 0.0
    weak = [k for k in range(n) if smax == 0 or s_full[k] <= UNIDENTIFIABLE_RATIO * smax]
    if m < n:
        for name in names:
            unidentifiable.append({"parameter": name, "reason": f"only {m} measured frequencies for {n} parameters"})
    else:
        flagged = set()
        for k in weak:
            comp = np.abs(Vt[k]) if k < Vt.shape[0] else np.zeros(n)
            involved = [names[i] for i in range(n) if comp[i] > 0.3]
            for name in involved:
                if name not in flagged:
                    flagged.add(name)
                    reason = ("the frequencies do not depend on it" if len(involved) == 1
                              else f"only a combination of {involved} is determined by the frequencies")
                    unidentifiable.append({"parameter": name, "reason": reason})
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_s2 = np.where(s_full > UNIDENTIFIABLE_RATIO * smax, 1.0 / np.where(s_full > 0, s_full, 1.0) ** 2, np.inf)
    cov_unit = (Vt.T * inv_s2) @ Vt if Vt.shape[0] == n else np.full((n, n), np.inf)
    dof = m - n
    s2 = 2.0 * float(r.cost) / dof if dof > 0 else None
    for i, name in enumerate(names):
        var_log = cov_unit[i, i] if np.isfinite(cov_unit[i, i]) else np.inf
        rel_pp = float(0.01 * np.sqrt(var_log)) if np.isfinite(var_log) else None
        stderr = float(fitted[i] * np.sqrt(s2 * var_log)) if (s2 is not None and np.isfinite(var_log)) else None
        uncertainty[name] = {"stderr": stderr, "relative_per_percent": rel_pp}
    updated = params.with_changes(**{n_: float(v) for n_, v in zip(names, fitted)})
    return UpdateResult(
        parameters=dict(zip(names, fitted.tolist())), initial=dict(zip(names, p0.tolist())), updated=updated,
        before=before, after=after, uncertainty=uncertainty, unidentifiable=unidentifiable,
        cost=float(0.5 * np.sum(resid**2)), alternatives=alternatives, pairing=methods, n_starts=len(starts),
    )
