"""Which measured frequency is which mode: every assignment of measured frequencies to mode
identities that the model fits exactly, and the two identities of eq. 15 that choose among them.

A modal test at one configuration gives frequencies, and without shapes nothing says which of
them is the pitch mode. Pairing by order of frequency decides it by accident: Table 4's
measured 284.4 and 302.2 Hz are 6 % apart, and a fit that pairs by order can end with the
model's pitch mode on the one and its high-order torsion mode on the other, or the other way
round, at the same cost. Here each assignment of the measured frequencies to the model's mode
identities (:data:`~ddfs.science.dynamics.modal.MODE_ROLES`; pitch is the mode with the largest
pitch share) is a hypothesis: the model is updated under each one
(:func:`~.updating.update_model`, ``pairing="role"``), and every hypothesis that fits exactly is
kept with its own parameters and predictions.

A second centre-of-gravity height tells them apart without fitting anything to it, by two
identities that hold for every parameter set of the 5-DOF model (docs/paper-notes.md, section 8):

1. **the product test**: Z_g enters K only through y' = y + Z_g theta_gx, a substitution of
   determinant 1, so the product of the non-zero natural frequencies is the same at every Z_g.
   The modes measured at the second height must therefore carry, between them, the product
   the hypothesis gives their identities at the first (the modes not measured there, the
   torsion modes at X_g = 0, which do not move with Z_g, are taken from the hypothesis's own
   model, which keeps the product exactly). The product is blind to which of two modes is
   which, so two hypotheses that exchange the identities of the measured pair tie.
2. **the sum identity**: only K55 = Z_g^2 (k_e1 + k_e2) + a^2 k_bz depends on Z_g on the
   diagonal, so the sum of omega^2 rises by exactly (Z_1^2 - Z_0^2) (k_e1 + k_e2) / J_gx. With
   the hypothesis's fitted screws, the measured rise implies a J_gx; of hypotheses tied by the
   product, the one whose implied J_gx is nearest the rig's is taken.

Without a second height the hypothesis nearest the starting rig's own modes is taken (the sum
of |ln(f_measured / f_rig)| over the identities), and all of them are reported: at one height
the frequencies alone cannot tell them apart.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..dynamics.modal import MODE_ROLES, modes
from ..errors import InvalidInput
from ..rig import RigParameters
from .updating import Target, TargetMode, UpdateResult, target_role, update_model

__all__ = ["Hypothesis", "IdentityStudy", "EXACT_RMS", "PRODUCT_TIE", "PRODUCT_CONSISTENT", "identity_hypotheses", "study_identities",
           "refit", "product_ratio", "implied_J_gx", "prior_distance"]

#: A hypothesis fits exactly when its rms relative frequency error is below this: far below
#: any measurement (a modal test resolves 1e-3 at best), far above the least-squares round-off
#: (1e-15 here). A hypothesis the model cannot reach stops at 1e-2 or more.
EXACT_RMS = 1e-8

#: Two hypotheses tie in the product test when their ratios agree to this (in log): a part in a
#: thousand, the resolution of a modal test's frequencies. Hypotheses that put the same measured
#: frequencies on the identities measured at the second height (only exchanged between the two)
#: agree to 1e-5 (the difference is how little the unmeasured torsion modes move in each one's
#: model); those that put other frequencies there differ by the frequencies' own spacing (6 %
#: between Table 4's 284.4 and 302.2 Hz).
PRODUCT_TIE = 1e-3

#: A hypothesis passes the product test when the product it predicts is within this (in log) of
#: the measured one. The identity is exact in the model; the machine departs from it because
#: the workpiece that raises the centre of gravity also adds mass and inertia that the model
#: keeps fixed (section 3.2 says so). 5 % allows for that generously (the paper's machine gives
#: 0.8 % under its best hypothesis, the next one 5.4 %).
PRODUCT_CONSISTENT = 0.05


@dataclass(frozen=True)
class Hypothesis:
    """One assignment of the measured frequencies to mode identities and the model updated under it.

    Attributes
    ----------
    roles : tuple of str
        The identity (:data:`MODE_ROLES`) of each measured elastic frequency, in the given order.
    fit : UpdateResult
    rms : float
        Rms relative frequency error of the fit.
    """

    roles: tuple[str, ...]
    fit: UpdateResult
    rms: float

    @property
    def exact(self) -> bool:
        return self.rms <= EXACT_RMS

    def by_role(self, frequencies_hz: Sequence[float]) -> dict[str, float]:
        return dict(zip(self.roles, map(float, frequencies_hz)))


@dataclass(frozen=True)
class IdentityStudy:
    """Every exact hypothesis, the tests at a second height, and the one chosen.

    Attributes
    ----------
    frequencies_hz : list of float
        The measured elastic frequencies at the first configuration.
    Z_g, X_g : float
        The first configuration, m.
    hypotheses : list of Hypothesis
        The exact ones, in the order tried.
    tried : int
        Assignments tried (the exact ones and those the model cannot reach).
    tests : list of dict
        Per hypothesis: ``{"product_ratio", "implied_J_gx", "prior_distance"}`` (the first two
        None without a second height).
    chosen : int
        Index into ``hypotheses``.
    reason : str
        Why that one, in one sentence.
    second : dict or None
        ``{"Z_g", "X_g", "modes": {role: Hz}}`` of the second height used by the tests.
    """

    frequencies_hz: list[float]
    Z_g: float
    X_g: float
    hypotheses: list[Hypothesis]
    tried: int
    tests: list[dict]
    chosen: int
    reason: str
    second: dict | None = None

    @property
    def best(self) -> Hypothesis:
        return self.hypotheses[self.chosen]


def _rms(fit: UpdateResult) -> float:
    errs = [r["relative_error"] for r in fit.after if r["relative_error"] is not None]
    return float(np.sqrt(np.mean(np.square(errs)))) if errs else 0.0


def _target(frequencies_hz: Sequence[float], roles: Sequence[str], Z_g: float, X_g: float) -> Target:
    return Target(modes=(TargetMode(0.0),) + tuple(TargetMode(float(f), r) for f, r in zip(frequencies_hz, roles)),
                  Z_g=Z_g, X_g=X_g, label="identity hypothesis", pairing="role")


def identity_hypotheses(params: RigParameters, frequencies_hz: Sequence[float], *, Z_g: float = 0.0, X_g: float = 0.0,
                        parameters: Sequence[str], ties: Mapping[str, str] | None = None,
                        bounds: Mapping[str, tuple[float, float]] | None = None, n_starts: int = 1,
                        seed: int = 0) -> tuple[list[Hypothesis], int]:
    """Update ``params`` under every assignment of ``frequencies_hz`` to the elastic identities.

    Parameters
    ----------
    params : RigParameters
        The starting rig (the first start of every fit).
    frequencies_hz : sequence of float
        Measured elastic natural frequencies at (Z_g, X_g), Hz, at most four (the 5-DOF model's
        elastic modes).
    parameters, ties, bounds, n_starts
        Passed to :func:`~.updating.update_model` (one fit per assignment).

    Returns
    -------
    exact : list of Hypothesis
        The assignments the model fits exactly (:data:`EXACT_RMS`).
    tried : int
        How many assignments were fitted (those with the low-order torsion above the high-order
        one are not: :func:`_torsion_in_order`).
    """
    freqs = [float(f) for f in frequencies_hz]
    elastic = [r for r in MODE_ROLES if r != "rigid"]
    if not freqs or len(freqs) > len(elastic) or min(freqs) <= 0:
        raise InvalidInput(f"give 1 to {len(elastic)} measured elastic frequencies > 0 Hz, got {freqs}")
    exact, tried = [], 0
    for roles in itertools.permutations(elastic, len(freqs)):
        if not _torsion_in_order(freqs, roles):
            continue
        fit = update_model(params, [_target(freqs, roles, Z_g, X_g)], parameters=parameters, ties=ties, bounds=bounds,
                           n_starts=n_starts, rng=np.random.default_rng(seed))
        tried += 1
        h = Hypothesis(roles=tuple(roles), fit=fit, rms=_rms(fit))
        if h.exact:
            exact.append(h)
    return exact, tried


def _torsion_in_order(freqs: Sequence[float], roles: Sequence[str]) -> bool:
    """Whether the low-order torsion lies below the high-order one, as the names say: in the
    torsion pair the nuts follow the yawing stage in the lower mode and twist against it in the
    upper (the stiffness coupling between the nuts' differential motion and the yaw is negative,
    so the lower eigenvector has both in phase); an assignment the other way round is no
    hypothesis of this model."""
    at = dict(zip(roles, freqs))
    return not ("low-order torsion" in at and "high-order torsion" in at) or at["low-order torsion"] < at["high-order torsion"]


def refit(h: Hypothesis, params: RigParameters, frequencies_hz: Sequence[float], *, Z_g: float, X_g: float,
          parameters: Sequence[str], ties: Mapping[str, str] | None = None,
          bounds: Mapping[str, tuple[float, float]] | None = None) -> Hypothesis:
    """The same identities fitted again from ``params`` (e.g. with another value of a held field)."""
    fit = update_model(params, [_target(frequencies_hz, h.roles, Z_g, X_g)], parameters=parameters, ties=ties,
                       bounds=bounds, n_starts=1)
    return Hypothesis(roles=h.roles, fit=fit, rms=_rms(fit))


def _model_by_role(rig: RigParameters, Z_g: float, X_g: float) -> dict[str, float]:
    return {m.role: m.frequency_hz for m in modes(rig, Z_g=Z_g, X_g=X_g).modes if m.role != "rigid"}


def product_ratio(h: Hypothesis, frequencies_hz: Sequence[float], second: Mapping[str, float], *, Z_g: float,
                  X_g: float) -> float:
    """Identity 1: (product of the frequencies measured at the second height, times the
    hypothesis model's there for the identities not measured) / (product of the measured
    frequencies at the first). 1 when the hypothesis is the measured machine's."""
    model = _model_by_role(h.fit.updated, Z_g, X_g)
    at_second = [second.get(role, model[role]) for role in h.roles]
    return float(np.prod(at_second) / np.prod(frequencies_hz))


def implied_J_gx(h: Hypothesis, frequencies_hz: Sequence[float], second: Mapping[str, float], *, Z_0: float,
                 Z_g: float, X_g: float) -> float | None:
    """Identity 2: the J_gx (kg m^2) the measured rise of the sum of omega^2 implies with the
    hypothesis's screws, (Z_1^2 - Z_0^2) (k_e1 + k_e2) / (sum omega_1^2 - sum omega_0^2);
    None when the sum does not rise."""
    model = _model_by_role(h.fit.updated, Z_g, X_g)
    w = 2.0 * np.pi
    rise = sum((w * second.get(role, model[role])) ** 2 for role in h.roles) - sum((w * f) ** 2 for f in frequencies_hz)
    if rise <= 0:
        return None
    rig = h.fit.updated
    return float((Z_g**2 - Z_0**2) * (rig.k_e1 + rig.k_e2) / rise)


def prior_distance(h: Hypothesis, frequencies_hz: Sequence[float], prior: RigParameters, *, Z_g: float, X_g: float) -> float:
    """Sum over the identities of |ln(f_measured / f_prior)|: how far the hypothesis moves the
    starting rig's modes."""
    model = _model_by_role(prior, Z_g, X_g)
    return float(sum(abs(np.log(f / model[role])) for f, role in zip(frequencies_hz, h.roles)))


def study_identities(params: RigParameters, frequencies_hz: Sequence[float], *, Z_g: float = 0.0, X_g: float = 0.0,
                     second: Mapping | None = None, parameters: Sequence[str],
                     ties: Mapping[str, str] | None = None, bounds: Mapping[str, tuple[float, float]] | None = None,
                     n_starts: int = 1, seed: int = 0) -> IdentityStudy:
    """Every exact hypothesis (:func:`identity_hypotheses`), tested and one chosen (module docstring).

    Parameters
    ----------
    second : mapping, optional
        ``{"Z_g": m, "X_g": m, "modes": {identity or paper name: Hz}}``: modes measured at a
        second height (at the same X_g), used only to choose among the exact hypotheses.

    Raises
    ------
    ValueError
        When no assignment fits exactly.
    """
    freqs = [float(f) for f in frequencies_hz]
    found, tried = identity_hypotheses(params, freqs, Z_g=Z_g, X_g=X_g, parameters=parameters, ties=ties,
                                       bounds=bounds, n_starts=n_starts, seed=seed)
    if not found:
        raise InvalidInput(f"no assignment of {freqs} Hz to the model's mode identities is fitted exactly by "
                         f"{list(parameters)} ({tried} tried)")
    sec = None
    if second is not None:
        sec = {"Z_g": float(second["Z_g"]), "X_g": float(second.get("X_g", X_g)),
               "modes": {target_role(TargetMode(float(f), name)): float(f) for name, f in second["modes"].items()}}
        if abs(sec["X_g"] - X_g) > 1e-9:
            raise InvalidInput(f"the second height must be measured at the same X_g ({X_g} m), got {sec['X_g']} m")
    tests = []
    for h in found:
        entry = {"prior_distance": prior_distance(h, freqs, params, Z_g=Z_g, X_g=X_g),
                 "product_ratio": None, "implied_J_gx": None}
        if sec is not None:
            entry["product_ratio"] = product_ratio(h, freqs, sec["modes"], Z_g=sec["Z_g"], X_g=X_g)
            entry["implied_J_gx"] = implied_J_gx(h, freqs, sec["modes"], Z_0=Z_g, Z_g=sec["Z_g"], X_g=X_g)
        tests.append(entry)
    if sec is None:
        chosen = int(np.argmin([t["prior_distance"] for t in tests]))
        reason = ("no second height measured: the hypothesis nearest the starting rig's own modes (sum of "
                  "|ln(f_measured / f_rig)|); at one height the frequencies cannot tell the hypotheses apart")
    else:
        miss = np.array([abs(np.log(t["product_ratio"])) for t in tests])
        tied = [i for i in range(len(found)) if miss[i] <= miss.min() + PRODUCT_TIE]
        held = params.J_gx_effective

        def j_miss(i):
            j = tests[i]["implied_J_gx"]
            return np.inf if j is None else abs(np.log(j / held))

        chosen = min(tied, key=j_miss)
        reason = (f"the product test: the product of the frequencies measured at Z_g = {1e3 * sec['Z_g']:.0f} mm is "
                  f"{tests[chosen]['product_ratio']:.3f} times what this hypothesis gives their identities at "
                  f"Z_g = {1e3 * Z_g:.0f} mm (1 exactly for the measured machine)")
        if len(tied) > 1:
            reason += (f"; {len(tied)} hypotheses tie in it (they exchange the identities of the measured pair), and "
                       f"of those the sum identity implies J_gx = {tests[chosen]['implied_J_gx']:.3g} kg m^2 for this "
                       f"one, nearest the rig's {held:.3g} kg m^2")
        if miss[chosen] > PRODUCT_CONSISTENT:
            reason += (f"; but it misses by {100 * (tests[chosen]['product_ratio'] - 1):+.0f} %: no exact hypothesis of "
                       "this rig agrees with the second height, so this reading of the rig is not the measured machine")
    return IdentityStudy(frequencies_hz=freqs, Z_g=float(Z_g), X_g=float(X_g), hypotheses=found, tried=tried,
                         tests=tests, chosen=chosen, reason=reason, second=sec)
