"""Tables 5-7 simulated for a rig with the closed-loop core (:mod:`ddfs.science.control`), in the
printed units (degrees, micrometres), keyed as :func:`.paper_tables.table_cells` reads them.

- Table 5: maximum pitch error of a trapezoidal move at 100 mm/s and 1 m/s^2 (section 4.1.1)
  under the parallel uncoupled controller (``pid``), at (l2 - l1) = 0, 0.25 L, L (X_g = 0, L/8,
  L/2, since l2 - l1 = 2 X_g) and Z_g = 0, 150, 300 mm; the two "maximum variation" rows as the
  paper computes them (see :func:`.paper_tables._table5_variation`).
- Table 6: maximum and mean absolute synchronous error y2 - y1 on the paper's sinusoid (200 mm
  peak at 100 mm/s) under ``pid``, the plant being the 5-DOF model ("proposed") or the normal
  2-DOF model, at (l2 - l1)/L = 0, 0.25, 1.
- Table 7: maximum and mean tracking (the larger of the two axes) and synchronous errors on the
  same sinusoid under ``nccsmc`` and ``ccsmc`` at X_g = 0.
"""

from __future__ import annotations

import numpy as np

from .. import paper
from ..control import point_to_point, run, sinusoid
from ..rig import RigParameters

__all__ = ["SIMULATED", "table5", "table6", "table7"]

# Each table function returns ({(row label, column key): value in the printed unit}, one
# sentence on what the simulation reproduces), the sentence computed from the values.

_X_OF = {"0": 0.0, "0.25L": 0.125, "L": 0.5}  # X_g / L for the printed (l2 - l1)
_DEG = 180.0 / np.pi
_UM = 1e6


def _sinusoid():
    return sinusoid(amplitude_m=0.1, peak_velocity=0.1)


def _ratio_range(values: dict, rows, keys) -> tuple[float, float]:
    ratios = [values[(label, key)] / row[key] for label, row in rows for key in keys
              if (label, key) in values and row[key]]
    return min(ratios), max(ratios)


def table5(params: RigParameters) -> tuple[dict, str]:
    traj = point_to_point(distance_m=0.2, v_max=0.1, a_max=1.0)
    out, grid = {}, {}
    for row in paper.TABLE5:
        rig = params.with_changes(X_g=_X_OF[row["l2_minus_l1"]] * params.L, Z_g=row["Z_g_m"])
        pitch = run(rig, controller="pid", trajectory=traj).metrics()["pitch_max"] * _DEG
        label = f"{row['l2_minus_l1']}, Z_g = {row['Z_g_mm']} mm"
        out[(label, "simulated_deg")] = pitch
        out[(label, "simulated_deg", "note")] = "pid, trapezoid 100 mm/s, 1 m/s^2"
        grid[(row["l2_minus_l1"], row["Z_g_mm"])] = pitch
    by_x = grid[("L", 0)] - grid[("0", 0)]
    by_z = max(grid[(x, 300)] - grid[(x, 0)] for x in _X_OF)
    out[(paper.TABLE5_VARIATION[0]["row"], "simulated_deg")] = by_x
    out[(paper.TABLE5_VARIATION[1]["row"], "simulated_deg")] = by_z
    raised = [(f"{r['l2_minus_l1']}, Z_g = {r['Z_g_mm']} mm", r) for r in paper.TABLE5 if r["Z_g_mm"] > 0]
    lo, hi = _ratio_range(out, raised, ("simulated_deg",))
    zero = max(grid[(x, 0)] for x in _X_OF)
    grows = all(grid[(x, 0)] <= grid[(x, 150)] <= grid[(x, 300)] for x in _X_OF)
    sentence = (f"Simulated (pid, 100 mm/s, 1 m/s^2) the maximum pitch error {'grows' if grows else 'does not grow'} with Z_g "
                f"as printed, but at {lo:.2g}-{hi:.2g} times the printed simulation at Z_g = 150 and 300 mm, and "
                f"{zero:.2g} deg at Z_g = 0, where the paper prints 1.06-1.58e-3 deg: in eq. 13-16 the drive forces pitch "
                "the stage only through T_gx = (F_e1 + F_e2) Z_g (eq. 3), so the printed simulation holds a pitch source "
                "the equations do not (the assembly error theta_gx^0 of eq. 33 would be one).")
    return out, sentence


def table6(params: RigParameters) -> tuple[dict, str]:
    out = {}
    for pos in (0.0, 0.25, 1.0):
        rig = params.with_changes(X_g=pos * params.L / 2.0)
        for model, key in (("paper", "proposed_um"), ("two_dof", "two_dof_um")):
            m = run(rig, controller="pid", trajectory=_sinusoid(), model=model).metrics()
            out[(f"(l2-l1)/L = {pos} max", key)] = m["sync_max"] * _UM
            out[(f"(l2-l1)/L = {pos} avg", key)] = m["sync_avg"] * _UM
    rows = [(r["row"], r) for r in paper.TABLE6]
    lo, hi = _ratio_range(out, rows, ("proposed_um",))
    grows = out[("(l2-l1)/L = 0.0 max", "proposed_um")] < out[("(l2-l1)/L = 0.25 max", "proposed_um")] < out[("(l2-l1)/L = 1.0 max", "proposed_um")]
    closer = sum(abs(out[(label, "proposed_um")] - r["experiment_um"]) < abs(out[(label, "two_dof_um")] - r["experiment_um"]) for label, r in rows)
    sentence = (f"Simulated (pid on the 200 mm / 100 mm/s sinusoid) the 5-DOF model's synchronous errors are {lo:.2g}-{hi:.2g} "
                f"times the printed ones and {'grow' if grows else 'do not grow'} as the stage moves to the side (Fig. 18); "
                f"the 5-DOF plant is nearer the measured value than the 2-DOF plant in {closer} of 6 rows (the paper: 6). "
                "The printed magnitudes depend on the paper's gains and disturbances, which it does not give.")
    return out, sentence


def table7(params: RigParameters) -> tuple[dict, str]:
    out = {}
    for controller, key in (("nccsmc", "nccsmc_um"), ("ccsmc", "ccsmc_um")):
        m = run(params.with_changes(X_g=0.0, Z_g=0.0), controller=controller, trajectory=_sinusoid()).metrics()
        out[("max tracking error", key)] = max(m["tracking_max_y1"], m["tracking_max_y2"]) * _UM
        out[("avg tracking error", key)] = max(m["tracking_avg_y1"], m["tracking_avg_y2"]) * _UM
        out[("max synchronous error", key)] = m["sync_max"] * _UM
        out[("avg synchronous error", key)] = m["sync_avg"] * _UM
    better = sum(out[(r["row"], "ccsmc_um")] < out[(r["row"], "nccsmc_um")] for r in paper.TABLE7)
    sentence = (f"Simulated with the default gains of ddfs.science.control, CCSMC is below NCCSMC in {better} of 4 rows (the "
                "paper: 4 of 4); the paper gives neither its gains (lambda, kappa, phi) nor its disturbances, so the "
                "magnitudes are the defaults' and not a reproduction.")
    return out, sentence


SIMULATED = {"Table 5": table5, "Table 6": table6, "Table 7": table7}
