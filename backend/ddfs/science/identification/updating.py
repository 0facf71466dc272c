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

A target may fix the pairing (``Target.pairing``), e.g. "order" when a paper's printed mode
names or shapes are known not to match the model's energy-based names, or "role": each
measured mode names the identity it is taken to have (``"pitch"``, ``"axial"``, a torsion
mode, or a paper name such as ``"pitch and torsion"``) and is paired with the model mode of
that identity (:func:`~ddfs.science.dynamics.modal.mode_roles`: pitch is the mode with the
largest pitch share, wherever it lies in frequency). Which identity each measured frequency
has is then a hypothesis; :mod:`.mode_identity` tries them all.

A measured 0 Hz mode is paired with the rigid-body mode and kept out of the residuals (a
relative error of a zero frequency is undefined).

With ``shape_weight`` > 0 every measured mode that carries a shape adds the residual
``shape_weight * (1 - MAC)`` against its paired model mode, so printed or measured shapes
take part in the fit and not only in the pairing.

Identifiability is reported at two levels: ``unidentifiable`` for exact null directions of
the Jacobian (singular value ratio below :data:`UNIDENTIFIABLE_RATIO`), and
``weakly_determined`` for parameters that move by more than :data:`WEAK_PER_PERCENT` (10 %)
when every frequency moves by 1 % (see :func:`identifiability`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..dynamics.kinematics import location_vector
from ..dynamics.mac import COMPARISON_MAX_RATIO, mac, pair_by_mac
from ..dynamics.modal import MODE_NAMES, MODE_ROLES, classify_modes, mode_roles, role_of_name, solve_model
from ..dynamics.model import check_model, model_inputs
from ..errors import InvalidInput
from ..rig import RigParameters, x_g_error

__all__ = ["FITTABLE", "TargetMode", "Target", "UpdateResult", "update_model", "identifiability",
           "UNIDENTIFIABLE_RATIO", "WEAK_PER_PERCENT", "PAIRINGS", "MACHINE_TOOL_BOUNDS", "target_role"]

#: Rig fields that model updating may adjust (positive physical quantities).
FITTABLE = ("m_y1", "m_y2", "m_s", "m_r1", "m_r2", "J_gz", "J_gx", "k_e1", "k_e2", "k_bx", "k_bz")

#: Singular values of the log-space Jacobian below this fraction of the largest mark a
#: parameter combination the data cannot determine at all (an exact null direction, up to
#: the finite-difference noise of the Jacobian).
UNIDENTIFIABLE_RATIO = 1e-6

#: A parameter is *weakly determined* when a 1 % error in every measured frequency moves it
#: by more than this fraction (10 %). Why 10 %: a stiffness or mass that sets one frequency
#: on its own moves by 2 % per 1 % (f ~ sqrt(k / m)), so 10 % is five times what a
#: well-posed fit amplifies; and frequencies from a hammer test on a machine are rarely
#: better than 1 % (Table 4's model errors are 6-13 %), so such a parameter's fitted value
#: is mostly the measurement error. An exact null direction gives infinity.
WEAK_PER_PERCENT = 0.10

#: How a target's measured modes may be paired with model modes (None: automatic).
PAIRINGS = ("mac", "name", "order", "role")

#: A search box of physically plausible values for a machine-tool feed drive: screw drives and
#: profile-rail blocks between 1e6 and 1e10 N/m (a soft belt-like drive to a very stiff
#: preloaded rail), stage inertias from 1 to 300 kg m^2 (a tenth of eq. 22's 8.86 kg m^2 for the
#: paper's stage up to six times Table 1's printed 51 kg m^2).
MACHINE_TOOL_BOUNDS: dict[str, tuple[float, float]] = {
    "k_e1": (1e6, 1e10), "k_e2": (1e6, 1e10), "k_bx": (1e6, 1e10), "k_bz": (1e6, 1e10),
    "J_gz": (1.0, 300.0), "J_gx": (1.0, 300.0)}


def target_role(mode: "TargetMode") -> str:
    """The identity (:data:`~ddfs.science.dynamics.modal.MODE_ROLES`) a measured mode is taken to
    have under ``pairing="role"``: its name, a role or one of the paper's mode names."""
    if mode.name in MODE_NAMES:  # "axial" at 0 Hz is the rigid-body mode
        return role_of_name(mode.name, mode.frequency_hz)
    if mode.name in MODE_ROLES:
        return mode.name
    raise InvalidInput(f"pairing 'role' needs every measured mode named by a role {list(MODE_ROLES)} or a mode name "
                     f"{list(MODE_NAMES)}, got {mode.name!r} at {mode.frequency_hz!r} Hz")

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
            raise InvalidInput(f"frequency_hz must be finite and >= 0 Hz, got {self.frequency_hz!r}")


@dataclass(frozen=True)
class Target:
    """Measured modes of one configuration; ``Z_g``/``X_g`` None means the rig's values (m)."""

    modes: tuple[TargetMode, ...]
    Z_g: float | None = None
    X_g: float | None = None
    label: str | None = None
    pairing: str | None = None

    def __post_init__(self):
        if self.pairing is not None and self.pairing not in PAIRINGS:
            raise InvalidInput(f"pairing must be one of {list(PAIRINGS)} or None, got {self.pairing!r}")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Target":
        modes = tuple(m if isinstance(m, TargetMode) else TargetMode(
            float(m["frequency_hz"]), m.get("name"), m.get("shape")) for m in data["modes"])
        return cls(modes=modes, Z_g=data.get("Z_g"), X_g=data.get("X_g"), label=data.get("label"),
                   pairing=data.get("pairing"))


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
        ``{"configuration", "mode", "model_mode", "name", "model_name", "model_hz", "measured_hz",
        "relative_error"}`` per paired measured mode (``mode``: 0-based index of the measured
        mode in its target; ``model_mode``: of the model mode it is paired with, in order of
        frequency); relative error |model - measured| / measured (None for 0 Hz).
    uncertainty : dict
        Per parameter: ``stderr`` (SI, from the Jacobian and the residual variance; None when
        there are no more residuals than parameters) and ``relative_per_percent`` (relative
        change of the parameter caused by a 1 % error in the frequencies, from (J^T J)^-1).
    unidentifiable : list of dict
        ``{"parameter", "reason"}`` for parameters the data cannot determine.
    weakly_determined : list of dict
        Parameters the frequencies determine only weakly (:func:`identifiability`).
    identifiability : dict
        The numbers behind both lists: singular value ratios, their directions, per-percent
        sensitivities and the thresholds.
    cost : float
        0.5 * sum of squared residuals at the solution (relative frequency errors, plus
        ``shape_weight * (1 - MAC)`` terms when shapes are fitted).
    shapes : list of dict
        ``{"configuration", "mode", "mac"}`` for every measured mode with a shape, at the solution.
    ties : dict of str to str
        Fields set equal to a fitted parameter (e.g. ``{"k_e2": "k_e1"}``).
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
    weakly_determined: list[dict] = field(default_factory=list)
    identifiability: dict = field(default_factory=dict)
    shapes: list[dict] = field(default_factory=list)
    ties: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "parameters": dict(self.parameters), "initial": dict(self.initial),
            "updated": self.updated.to_dict(), "before": self.before, "after": self.after,
            "uncertainty": self.uncertainty, "unidentifiable": self.unidentifiable,
            "weakly_determined": self.weakly_determined, "identifiability": self.identifiability,
            "cost": self.cost, "alternatives": self.alternatives, "pairing": list(self.pairing),
            "n_starts": self.n_starts, "shapes": self.shapes, "ties": dict(self.ties),
        }


class _Problem:
    """Model frequencies and pairing for all configurations at once."""

    def __init__(self, params: RigParameters, targets: Sequence[Target], names: Sequence[str], model: str,
                 ties: Mapping[str, str] | None = None, shape_weight: float = 0.0):
        self.params, self.targets, self.names, self.model = params, list(targets), list(names), model
        self.ties = dict(ties or {})
        self.shape_weight = float(shape_weight)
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
        overrides.update({tied: overrides[source] for tied, source in self.ties.items()})
        sol, _ = solve_model(model_inputs(self.params, overrides), self.model)
        return sol.frequencies_hz, classify_modes(sol, self.model), sol.shapes, sol.omega2, mode_roles(sol, self.model)

    def pair(self, c: int, freqs, names, shapes, omega2, roles) -> tuple[list[int], str]:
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
            raise InvalidInput(f"configuration {c} has {len(el_t)} elastic measured modes but the model has only {len(elastic)}")
        rows = self.shape_rows[c]
        forced = target.pairing
        if forced == "role":
            return self._pair_by_role(c, roles), "role"
        if forced == "order":
            for i, j in zip(sorted(el_t, key=lambda i: meas[i]), elastic):
                out[i] = j
            return out, "order"
        if forced == "mac" and not all(rows[i] is not None for i in el_t):
            raise InvalidInput(f"configuration {c}: pairing 'mac' needs a shape on every elastic measured mode")
        if el_t and all(rows[i] is not None for i in el_t) and forced in (None, "mac"):
            S = np.zeros((len(el_t), len(elastic)))
            for a, i in enumerate(el_t):
                B, v = rows[i]
                S[a] = mac(v, B @ shapes[:, elastic])[0]
            # MAC with the frequency distance, inside the comparison's window first (as the
            # modal comparison pairs): corner sensors cannot tell the two torsion modes apart,
            # and a look-alike several times away is not the mode measured.
            ri, ci = pair_by_mac(S, meas[el_t], freqs[elastic], max_ratio=COMPARISON_MAX_RATIO, drop_outside=False)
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

    def _pair_by_role(self, c: int, roles: np.ndarray) -> list[int]:
        """Each measured mode with the model mode of its named identity (one mode per identity;
        an unnamed 0 Hz mode is the rigid-body mode)."""
        wanted = ["rigid" if m.name is None and m.frequency_hz == 0.0 else target_role(m) for m in self.targets[c].modes]
        doubled = sorted({r for r in wanted if wanted.count(r) > 1})
        if doubled:
            raise InvalidInput(f"configuration {c}: pairing 'role' names {doubled} for more than one measured mode")
        have = [MODE_ROLES[k] for k in roles]
        out = [-1] * len(wanted)
        for i, role in enumerate(wanted):
            if role not in have:
                raise InvalidInput(f"configuration {c}: the {self.model} model has no {role!r} mode (it has {have})")
            out[i] = have.index(role)
        return out

    def shape_mac(self, c: int, i: int, shape: np.ndarray) -> float:
        """MAC of measured mode i of configuration c with a model shape (over its locations)."""
        B, v = self.shape_rows[c][i]
        return float(mac(v, B @ shape)[0, 0])

    def evaluate(self, values: np.ndarray):
        """Residuals (frequencies first, then shape terms), the pairing table, the methods
        and the MAC of every measured mode that has a shape."""
        freqs, names, shapes, omega2, roles = self.solve(values)
        res, shape_res, tables, methods, macs = [], [], [], [], []
        for c, target in enumerate(self.targets):
            idx, method = self.pair(c, freqs[c], names[c], shapes[c], omega2[c], roles[c])
            methods.append(method)
            for i, j in enumerate(idx):
                fm, f = float(freqs[c, j]), float(self.measured[c][i])
                if f > 0:
                    res.append((fm - f) / f)
                tables.append({
                    "configuration": {"label": target.label, "Z_g": float(self.Z[c]), "X_g": float(self.X[c])},
                    "mode": i, "model_mode": int(j), "name": target.modes[i].name, "model_name": str(names[c, j]),
                    "model_hz": fm, "measured_hz": f,
                    "relative_error": abs(fm - f) / f if f > 0 else None,
                })
                if self.shape_rows[c][i] is not None:
                    value = self.shape_mac(c, i, shapes[c][:, j])
                    macs.append({"configuration": target.label, "mode": i, "mac": value})
                    if self.shape_weight > 0:
                        shape_res.append(self.shape_weight * (1.0 - value))
        self.n_frequency_residuals = len(res)
        return np.array(res + shape_res), tables, methods, macs

    def residuals(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(np.exp(x))[0]


def _name_agreement(table: list[dict]) -> int:
    return sum(1 for row in table if row["name"] is not None and row["name"] == row["model_name"])


def update_model(params: RigParameters, targets: Sequence[Target], *,
                 parameters: Sequence[str] = ("k_e1", "k_e2", "k_bx", "k_bz"),
                 bounds: Mapping[str, tuple[float, float]] | None = None,
                 n_starts: int = 12, rng: np.random.Generator | None = None,
                 model: str = "paper", ties: Mapping[str, str] | None = None,
                 shape_weight: float = 0.0) -> UpdateResult:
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
    ties : mapping of str to str, optional
        Fields that take the value of a fitted parameter, ``{"k_e2": "k_e1"}`` for one screw
        stiffness on both drives (eq. 15 has a single k_e).
    shape_weight : float
        Weight of the ``1 - MAC`` residual of each measured mode that has a shape (0: shapes
        only pair modes). 0.1 makes a MAC shortfall of 0.1 cost as much as a 1 % frequency error.

    Returns
    -------
    UpdateResult
        Among the starts with the lowest cost, the one whose model mode names agree best with
        the measured names is kept; the others are listed in ``alternatives``.
    """
    names, ties, targets = _checked_inputs(params, targets, parameters=parameters, ties=ties, shape_weight=shape_weight,
                                           n_starts=n_starts)
    p0, x_lo, x_hi = _log_bounds(params, names, bounds)
    problem = _Problem(params, targets, names, model, ties=ties, shape_weight=shape_weight)
    rng = np.random.default_rng(0) if rng is None else rng
    # Plain log-uniform starts. (Screening random points by their cost before the local fits
    # was tried and is worse: the frequency-only cost has one basin per assignment of model to
    # measured modes, and points near a wrong assignment often score best.)
    starts = [np.clip(np.log(p0), x_lo, x_hi)]
    starts += list(rng.uniform(x_lo, x_hi, size=(n_starts - 1, len(names))))
    r, alternatives = _best_of_starts(problem, starts, names, bounds=(x_lo, x_hi))
    fitted = np.exp(r.x)
    _, before, _, _ = problem.evaluate(p0)
    resid, after, methods, macs = problem.evaluate(fitted)
    report, uncertainty = _uncertainty(r, fitted, names, n_freq=problem.n_frequency_residuals)
    unidentifiable = report.pop("unidentifiable")
    weakly = report.pop("weakly_determined")
    changes = {n_: float(v) for n_, v in zip(names, fitted)}
    changes.update({tied: changes[source] for tied, source in ties.items()})
    updated = params.with_changes(**changes)
    return UpdateResult(
        parameters=dict(zip(names, fitted.tolist())), initial=dict(zip(names, p0.tolist())), updated=updated,
        before=before, after=after, uncertainty=uncertainty, unidentifiable=unidentifiable,
        cost=float(0.5 * np.sum(resid**2)), alternatives=alternatives, pairing=methods, n_starts=len(starts),
        weakly_determined=weakly, identifiability=report, shapes=macs, ties=ties,
    )


def _checked_inputs(params: RigParameters, targets: Sequence[Target], *, parameters: Sequence[str],
                    ties: Mapping[str, str] | None, shape_weight: float,
                    n_starts: int) -> tuple[list[str], dict[str, str], list[Target]]:
    """:func:`update_model`'s arguments checked, with messages that name the values: the
    fitted fields, the ties and the targets (dicts read as :class:`Target`)."""
    names = list(parameters)
    if not names:
        raise InvalidInput("parameters must name at least one field to fit")
    for n in names:
        if n not in FITTABLE:
            raise InvalidInput(f"cannot fit {n!r}; fittable fields are {list(FITTABLE)}")
    if len(set(names)) != len(names):
        raise InvalidInput(f"parameters must be distinct, got {names}")
    ties = dict(ties or {})
    for tied, source in ties.items():
        if tied not in FITTABLE or tied in names:
            raise InvalidInput(f"cannot tie {tied!r}: it must be a fittable field that is not itself fitted")
        if source not in names:
            raise InvalidInput(f"cannot tie {tied!r} to {source!r}: {source!r} is not among the fitted parameters {names}")
    if not (np.isfinite(shape_weight) and shape_weight >= 0):
        raise InvalidInput(f"shape_weight must be finite and >= 0, got {shape_weight!r}")
    targets = [t if isinstance(t, Target) else Target.from_dict(t) for t in targets]
    if not targets or not any(m.frequency_hz > 0 for t in targets for m in t.modes):
        raise InvalidInput("targets must hold at least one measured mode with frequency > 0 Hz")
    if n_starts < 1:
        raise InvalidInput(f"n_starts must be >= 1, got {n_starts!r}")
    for t in targets:
        why = x_g_error(params.X_g if t.X_g is None else t.X_g, params.L)
        if why is not None:
            raise InvalidInput(f"target {t.label!r}: {why}")
    return names, ties, targets


def _log_bounds(params: RigParameters, names: list[str],
                bounds: Mapping[str, tuple[float, float]] | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The starting values of ``names`` and the logarithms of their bounds (default a factor
    :data:`DEFAULT_BOUND_FACTOR` either side of the start)."""
    p0 = np.array([_current_value(params, n) for n in names])
    lo = np.array([(bounds or {}).get(n, (v / DEFAULT_BOUND_FACTOR, v * DEFAULT_BOUND_FACTOR))[0] for n, v in zip(names, p0)], dtype=float)
    hi = np.array([(bounds or {}).get(n, (v / DEFAULT_BOUND_FACTOR, v * DEFAULT_BOUND_FACTOR))[1] for n, v in zip(names, p0)], dtype=float)
    if np.any(lo <= 0) or np.any(hi <= lo):
        raise InvalidInput(f"bounds must satisfy 0 < low < high, got {dict(zip(names, zip(lo, hi)))}")
    return p0, np.log(lo), np.log(hi)


def _best_of_starts(problem: _Problem, starts: list[np.ndarray], names: list[str], *,
                    bounds: tuple[np.ndarray, np.ndarray]) -> tuple[Any, list[dict]]:
    """One bounded local fit (in log parameters) from each start; of the runs whose cost ties
    the lowest, the one whose model mode names agree best with the measured names, and the
    distinct others as alternatives (parameters, cost, name agreement)."""
    runs = []
    for x0 in starts:
        r = least_squares(problem.residuals, x0, bounds=bounds, method="trf",
                          x_scale=1.0, xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400)
        _, table, _, _ = problem.evaluate(np.exp(r.x))
        runs.append((float(r.cost), r, _name_agreement(table)))
    best_cost = min(c for c, _, _ in runs)
    tol = 1e-12 + 1e-6 * best_cost
    tied = [run for run in runs if run[0] <= best_cost + max(tol, 1e-3 * best_cost)]
    tied.sort(key=lambda run: (-run[2], run[0]))
    chosen = tied[0]
    alternatives: list[dict] = []
    for cost, r, agree in sorted(runs, key=lambda run: run[0]):
        if cost <= best_cost + max(tol, 1e-3 * best_cost) and np.max(np.abs(r.x - chosen[1].x)) > _DISTINCT_LOG:
            if all(np.max(np.abs(r.x - np.log([a["parameters"][n] for n in names]))) > _DISTINCT_LOG for a in alternatives):
                alternatives.append({"parameters": dict(zip(names, np.exp(r.x).tolist())), "cost": cost,
                                     "name_agreement": agree})
    return chosen[1], alternatives


def _uncertainty(r: Any, fitted: np.ndarray, names: list[str], *, n_freq: int) -> tuple[dict, dict[str, dict]]:
    """Identifiability from the frequency rows of the fit's Jacobian (what the frequencies
    determine) and each parameter's standard error, scaled by the residual variance."""
    J = np.asarray(r.jac, dtype=float)[:n_freq]
    report = identifiability(J, names)
    dof = n_freq - len(names)
    s2 = 2.0 * float(r.cost) / dof if dof > 0 else None
    uncertainty: dict[str, dict] = {}
    for i, name in enumerate(names):
        var_log = report["variance_log"][i]
        rel_pp = report["relative_per_percent"][name]
        stderr = float(fitted[i] * np.sqrt(s2 * var_log)) if (s2 is not None and np.isfinite(var_log)) else None
        uncertainty[name] = {"stderr": stderr, "relative_per_percent": rel_pp}
    del report["variance_log"]
    return report, uncertainty


def _current_value(params: RigParameters, name: str) -> float:
    """The value of a fittable field that the model uses (eq. 22 inertias, reflected masses)."""
    if name == "J_gz":
        return params.J_gz_effective
    if name == "J_gx":
        return params.J_gx_effective
    if name in ("m_r1", "m_r2"):
        return params.reflected_mass("y" + name[-1])
    return float(getattr(params, name))


def identifiability(jacobian: np.ndarray, names: Sequence[str], *,
                    null_ratio: float = UNIDENTIFIABLE_RATIO, weak_per_percent: float = WEAK_PER_PERCENT) -> dict:
    """How well relative frequency residuals determine log-parameters.

    Parameters
    ----------
    jacobian : numpy.ndarray
        Shape (m, n): d ((f_model - f_measured) / f_measured)_i / d ln(p_j).
    names : sequence of str
        The n parameter names.
    null_ratio : float
        Singular values below ``null_ratio * s_max`` are exact null directions.
    weak_per_percent : float
        Threshold on ``relative_per_percent``.

    Returns
    -------
    dict
        ``unidentifiable``: ``{"parameter", "reason"}`` per parameter in a null direction (or
        all of them when m < n). ``weakly_determined``: ``{"parameter", "relative_per_percent",
        "singular_value_ratio", "direction", "reason"}`` per parameter that moves by more than
        ``weak_per_percent`` (relative) when the frequencies have independent 1 % errors:
        relative_per_percent_j = 0.01 sqrt([(J^T J)^-1]_jj), the standard deviation of ln p_j
        for residual errors of standard deviation 0.01; ``direction`` is the singular vector
        that contributes most to that variance (components above 0.3 in magnitude, unit
        length). Also ``singular_value_ratios`` (s_k / s_max, largest first),
        ``relative_per_percent`` per parameter (None for a null direction), ``variance_log``
        (per parameter, for unit residual variance; inf in a null direction), and the thresholds.
    """
    J = np.asarray(jacobian, dtype=float)
    names = list(names)
    m, n = J.shape
    out: dict = {"unidentifiable": [], "weakly_determined": [], "null_ratio": null_ratio,
                 "weak_per_percent": weak_per_percent}
    if m < n or n == 0:
        out["unidentifiable"] = [{"parameter": name, "reason": f"only {m} measured frequencies for {n} parameters"}
                                 for name in names]
        out.update(singular_value_ratios=[], relative_per_percent={name: None for name in names},
                   variance_log=[np.inf] * n)
        return out
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    smax = float(s.max()) if s.size else 0.0
    ratios = s / smax if smax > 0 else np.zeros_like(s)
    null = [k for k in range(n) if smax == 0 or ratios[k] <= null_ratio]
    flagged: set[str] = set()
    for k in null:
        involved = [names[i] for i in range(n) if abs(Vt[k, i]) > 0.3]
        for name in involved:
            if name not in flagged:
                flagged.add(name)
                reason = ("the frequencies do not depend on it" if len(involved) == 1
                          else f"only a combination of {', '.join(involved)} is determined by the frequencies")
                out["unidentifiable"].append({"parameter": name, "reason": reason})
    keep = ratios > null_ratio
    inv_s2 = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    contrib = Vt**2 * inv_s2[:, None]  # (k, j): direction k's share of var(ln p_j); 0 for null directions
    var_log = np.where(np.any(~keep[:, None] & (np.abs(Vt) > 0.3), axis=0), np.inf, np.sum(contrib, axis=0))
    rel = {name: (float(0.01 * np.sqrt(var_log[j])) if np.isfinite(var_log[j]) else None)
           for j, name in enumerate(names)}
    for j, name in enumerate(names):
        if name in flagged or rel[name] is None or rel[name] <= weak_per_percent:
            continue
        k = int(np.argmax(np.where(keep, contrib[:, j], -1.0)))
        direction = {names[i]: float(Vt[k, i]) for i in range(n) if abs(Vt[k, i]) > 0.3}
        out["weakly_determined"].append({
            "parameter": name, "relative_per_percent": rel[name], "singular_value_ratio": float(ratios[k]),
            "direction": direction,
            "reason": (f"a 1 % error in the frequencies moves it by {100 * rel[name]:.0f} % "
                       f"(threshold {100 * weak_per_percent:.0f} %); the data determine mainly "
                       + ("other parameters" if len(direction) < 2 else
                          f"the combination of {', '.join(sorted(direction))} poorly (singular value ratio {ratios[k]:.1e})")),
        })
    out["singular_value_ratios"] = ratios.tolist()
    out["relative_per_percent"] = rel
    out["variance_log"] = var_log.tolist()
    return out
