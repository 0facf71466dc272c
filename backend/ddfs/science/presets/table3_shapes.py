"""Which of Table 3's printed mode vectors a model can be held to, and each row's vector as a
mapping: used by the preset fit (:mod:`.paper_rig`) and by the comparison (:mod:`.comparison`),
which sits above the preset (it compares a rig, the preset by default).
"""

from __future__ import annotations

from ..dynamics.model import DOFS

#: Which of Table 3's printed vectors a model can be held to, and why (``fit``: used as a
#: shape target by the preset fit; ``clear``: a vector the 5-DOF model can produce at Z_g = 0).
TABLE3_SHAPE_USE: dict[str, dict] = {
    "w_1": {"clear": False, "fit": False,
            "reason": "the rigid-body mode of eq. 15 is [1, 1, 1, 0, 0] (nuts and stage together), "
                      "not the printed [1, 1, 0, 0, 0], which stretches both screws"},
    "w_2": {"clear": False, "fit": False,
            "reason": "theta_gz / y1 = -0.55 rad/m needs 1 - m_y w^2 / k_e = 0.55 l (row y1 of (K - w^2 M) phi = 0 "
                      "at 48.4 Hz): k_e = 3.2e7 N/m with the reflected 271 kg nut DOF (9e5 N/m with 7.5 kg), "
                      "while the axial mode and the Z_g trend need about 1.1e8 N/m; reported, not fitted"},
    "w_3": {"clear": False, "fit": False,
            "reason": "nuts and stage move the same way (0.35, 0.35, 1): no elastic mode of a free stage can, "
                      "since it must be mass-orthogonal to the rigid translation (sum of m_i y_i = 0)"},
    "w_4": {"clear": True, "fit": True,
            "reason": "yaw with the nuts following slightly (0.03, 0.03, 0, 1, 0): the high-order torsion mode"},
    "w_5": {"clear": False, "fit": False,
            "reason": "at Z_g = 0 pitch is exactly decoupled (every K_5j, j != 5, is proportional to Z_g), so no "
                      "parameter set gives 0.42 rad of yaw in it; the MAC is at most 1 / (1 + 0.42^2) = 0.850"},
}


def printed_shape(row: dict) -> dict[str, float]:
    """A Table 3 row's vector as a {DOF name: amplitude} mapping (printed mixed units)."""
    return {dof: float(v) for dof, v in zip(DOFS["paper"], row["vector"])}
