"""Why NCCSMC's simulated Table 7 cells come near the printed ones: Table 2's motor damping.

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

__all__ = ["reflected_damping", "nccsmc_damping_evidence"]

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
