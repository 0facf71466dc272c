"""Two computed reasons the printed Tables 6-7 are not the model's: the P-PI loop's synchronous
compliance (Table 6), and NCCSMC's dependence on Table 2's motor damping (Table 7).

**Table 6.** :func:`pid_compliance_evidence`: the closed loop linearised about rest, y2 - y1 on the
grating scales per newton of differential drive force, at the sinusoid's frequency and up to
10 Hz: 19-29 nm/N on the paper preset, with the study's gains and with a quarter of them. The
printed micrometres would need 120-190 N of sustained differential force.

**Table 7.** :func:`nccsmc_damping_evidence`.

Table 2 prints the rotor viscous damping B of the two motors as 0.00023 and 0.00019 N m s/rad
(read from its "kg m^2/sec"). Through the screw (eq. 34: F = 2 pi T / lead) a rotor damping is a
viscous force B (2 pi / lead)^2 v on its axis: 363 and 300 N s/m at the 5 mm lead, so at the
sinusoid's 0.1 m/s the two drives are braked about 6 N apart. NCCSMC's normal 2-DOF model
(eq. 34-35) has no friction or damping model and meets the difference as a yaw disturbance, the
synchronous error its cells report. The evidence: the same run with both motors given the mean of the two printed values (the
same total damping, no difference), and with the two exchanged. If NCCSMC's near agreement with
the printed 12.4 / 3.8 um were the model's physics, it would not hang on a 4e-5 N m s/rad
difference that Table 2 prints to two digits.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..control import run, sinusoid
from ..control.studies import fixed_gains
from ..rig import RigParameters

__all__ = ["reflected_damping", "nccsmc_damping_evidence", "synchronous_compliance", "pid_compliance_evidence"]

_UM = 1e6


def reflected_damping(B: float, lead: float) -> float:
    """A rotor's viscous damping B (N m s/rad) seen on its axis through a screw of ``lead`` (m):
    B (2 pi / lead)^2, N s/m (eq. 34's F = 2 pi T / lead with T = B * 2 pi v / lead)."""
    return float(B * (2.0 * np.pi / lead) ** 2)


def _run(params: RigParameters, design: RigParameters, b1: float, b2: float, controller: str) -> dict:
    motors = {"y1": dataclasses.replace(params.motors["y1"], B=b1), "y2": dataclasses.replace(params.motors["y2"], B=b2)}
    rig = params.with_changes(motors=motors, X_g=0.0, Z_g=0.0)
    m = run(rig, controller=controller, gains=fixed_gains(controller, design),
            trajectory=sinusoid(amplitude_m=0.1, peak_velocity=0.1)).metrics()
    return {"sync_max_um": m["sync_max"] * _UM, "sync_avg_um": m["sync_avg"] * _UM,
            "tracking_max_um": max(m["tracking_max_y1"], m["tracking_max_y2"]) * _UM}


def nccsmc_damping_evidence(params: RigParameters) -> dict:
    """NCCSMC and CCSMC on Table 7's sinusoid (X_g = Z_g = 0, the study's fixed gains) with the
    rotor damping of Table 2 as printed, both at their mean, and exchanged.

    Parameters
    ----------
    params : RigParameters
        The paper rig (needs ``motors`` with B and ``lead``).

    Returns
    -------
    dict
        ``{"rows": [{"case", "B_y1", "B_y2" (N m s/rad), "reflected_y1", "reflected_y2" (N s/m),
        "nccsmc": {sync_max_um, sync_avg_um, tracking_max_um}, "ccsmc": {...}}], "share": the
        fraction of NCCSMC's printed-damping average synchronous error that goes when the
        difference does, "sentence"}``.
    """
    b1, b2 = params.motors["y1"].B, params.motors["y2"].B
    mean = 0.5 * (b1 + b2)
    rows = []
    for case, (c1, c2) in (("as printed (Table 2)", (b1, b2)), ("both at the mean", (mean, mean)), ("exchanged", (b2, b1))):
        rows.append({"case": case, "B_y1": c1, "B_y2": c2, "reflected_y1": reflected_damping(c1, params.lead),
                     "reflected_y2": reflected_damping(c2, params.lead),
                     "nccsmc": _run(params, params, c1, c2, "nccsmc"), "ccsmc": _run(params, params, c1, c2, "ccsmc")})
    printed, equal = rows[0]["nccsmc"], rows[1]["nccsmc"]
    share = 1.0 - equal["sync_avg_um"] / printed["sync_avg_um"]
    diff_force = abs(rows[0]["reflected_y1"] - rows[0]["reflected_y2"]) * 0.1
    sentence = (f"NCCSMC's near agreement with the printed Table 7 is a coincidence of Table 2's motor damping: its "
                f"synchronous error is {printed['sync_max_um']:.3g} / {printed['sync_avg_um']:.3g} um (max / avg) with B = "
                f"{b1:.2g} and {b2:.2g} N m s/rad as printed ({rows[0]['reflected_y1']:.0f} and {rows[0]['reflected_y2']:.0f} N s/m "
                f"on the axes, {diff_force:.1f} N apart at 0.1 m/s), {equal['sync_max_um']:.3g} / {equal['sync_avg_um']:.3g} um "
                f"with both at their mean ({100 * share:.0f} % of the average gone) and "
                f"{rows[2]['nccsmc']['sync_max_um']:.3g} / {rows[2]['nccsmc']['sync_avg_um']:.3g} um exchanged. CCSMC, on the "
                f"5-DOF model with the rig's own damping, stays at {rows[0]['ccsmc']['sync_max_um']:.2g} um max in every case.")
    return {"rows": rows, "share": share, "sentence": sentence}


def synchronous_compliance(params: RigParameters, frequencies_hz, *, gains=None, controller: str = "pid") -> np.ndarray:
    """|s2 - s1| per newton of differential drive force (F2 - F1, split +/- half on the two
    axes) at ``frequencies_hz``, m/N, of the closed loop linearised about rest.

    The plant is the 5-DOF model of ``params`` (no friction: :func:`~ddfs.science.control.simulation.closed_loop_matrix`
    leaves it out), the controller ``controller`` designed on it with ``gains`` (default: the
    study's fixed gains); s1, s2 are the true grating-scale positions. The discrete loop's
    response at z = exp(j 2 pi f dt) is C (z I - A)^-1 B.
    """
    from ..control.controllers import design
    from ..control.plant import CONTROL_PERIOD_S, build_plant
    from ..control.simulation import closed_loop_matrix

    dt = CONTROL_PERIOD_S
    plant = build_plant(params, friction=False)
    law = design(controller, params, fixed_gains(controller, params) if gains is None else gains, dt=dt)
    A = closed_loop_matrix(plant, law)
    n, n_x = A.shape[0], plant.Ad.shape[0]
    force = plant.Bd[:, :2] @ np.diag(1.0 / plant.force_per_amp)  # N on each axis -> state
    B = np.zeros(n)
    B[:n_x] = force @ np.array([-0.5, 0.5])
    S = plant.state_sensor_matrix
    C = np.zeros(n)
    C[:S.shape[1]] = S[3] - S[2]  # scale y2 - scale y1
    out = []
    for f in np.atleast_1d(np.asarray(frequencies_hz, dtype=float)):
        z = np.exp(2j * np.pi * f * dt)
        out.append(abs(C @ np.linalg.solve(z * np.eye(n) - A, B)))
    return np.array(out)


def pid_compliance_evidence(params: RigParameters, *, printed_avg_um: float = 3.6, band_hz: tuple[float, float] = (0.159, 10.0)) -> dict:
    """The PID loop's synchronous compliance at Table 6's three positions, with the study's gains
    and a quarter of them, at the sinusoid's frequency (A omega = 0.1 m/s with A = 0.1 m: 1 rad/s)
    and its largest value over ``band_hz`` (below the first elastic mode); and the sustained
    differential force Table 6's printed average (``printed_avg_um``) would need at that
    compliance.
    """
    from .paper_simulated import _scaled_pid  # the same quarter gains as Table 5-6's summaries

    f0 = 1.0 / (2.0 * np.pi)
    band = np.geomspace(*band_hz, 60)
    rows = []
    for label, gains in (("study's gains", fixed_gains("pid", params)), ("a quarter of them", _scaled_pid(params, 0.25))):
        for pos in (0.0, 0.25, 1.0):
            rig = params.with_changes(X_g=pos * params.L / 2.0)
            at = float(synchronous_compliance(rig, [f0], gains=gains)[0])
            top = float(synchronous_compliance(rig, band, gains=gains).max())
            rows.append({"gains": label, "position": pos, "at_f0_nm_per_n": at * 1e9, "band_max_nm_per_n": top * 1e9})
    values = [r[k] for r in rows for k in ("at_f0_nm_per_n", "band_max_nm_per_n")]
    by = {(r["gains"], r["position"]): r["at_f0_nm_per_n"] for r in rows}
    raised = max(by[("a quarter of them", pos)] / by[("study's gains", pos)] for pos in (0.0, 0.25, 1.0))
    needed = (printed_avg_um * 1e3 / max(values), printed_avg_um * 1e3 / min(values))  # N, at the largest and smallest
    sentence = (f"Under the P-PI loop the synchronous compliance (y2 - y1 on the scales per newton of differential drive "
                f"force, the loop linearised) is {min(values):.0f}-{max(values):.0f} nm/N from the sinusoid's "
                f"{f0:.2f} Hz to {band_hz[1]:g} Hz at the three positions of Table 6, with the study's gains and with a quarter "
                f"of them: it barely depends on the gains (a quarter of them raises it by at most {raised:.2g} times). Table 6's printed {printed_avg_um:g} um average would need {needed[0]:.0f}-{needed[1]:.0f} N "
                "of sustained differential force; micrometres of y2 - y1 need a kinematic source instead.")
    return {"rows": rows, "needed_force_n": [float(x) for x in needed], "raised_by": float(raised), "sentence": sentence,
            "f0_hz": f0}
