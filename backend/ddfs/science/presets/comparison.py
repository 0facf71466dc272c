"""A rig's modes beside the paper's Table 3 / Table 4 and the Z_g trend of Figs. 10-12.

Shapes are compared by MAC over the five DOFs in Table 3's printed mixed units (m for y1, y2,
y; rad for the angles), the only units the paper gives for its vectors.
"""

from __future__ import annotations

import numpy as np

from .. import paper
from ..dynamics.mac import mac
from ..dynamics.modal import modes, role_of_name
from ..rig import RigParameters
from .paper_rig import paper_preset
from .table3_shapes import TABLE3_SHAPE_USE, printed_shape

__all__ = ["TABLE3_SHAPE_USE", "printed_shape", "table3_comparison", "zg_trend_comparison"]

def table3_comparison(params: RigParameters | None = None) -> list[dict]:
    """A rig's modes (the default preset's when omitted) at Z_g = X_g = 0 beside Table 3 and Table 4.

    Rows pair each Table 3 row with the rig's mode of the identity the paper's name gives it
    (w_5's "pitch and torsion" is the mode with the largest pitch share, wherever it lies in
    frequency; :func:`~ddfs.science.dynamics.modal.role_of_name`).

    Returns
    -------
    list of dict
        ``{"row", "paper_name", "paper_hz", "paper_vector", "model_name", "model_hz",
        "frequency_error", "mac", "shape_clear", "shape_note", "model_shape_scaled",
        "table4_row", "table4_measured_hz", "model_error_vs_measured", "paper_error_vs_measured"}``.
        ``frequency_error`` is |model - paper| / paper (None at 0 Hz); ``mac`` is the MAC of
        the printed vector with the model shape over the five DOFs; ``model_shape_scaled`` is
        the shape scaled to a largest component of 1, as Table 3 prints its vectors.
    """
    if params is None:
        params = paper_preset()
    res = modes(params, Z_g=0.0, X_g=0.0)
    measured = {r["predicted_hz"]: r for r in paper.TABLE4}
    rows = []
    for row in paper.TABLE3:
        mode = res.by_role(role_of_name(row["name"], row["frequency_hz"]))
        shape = np.array([mode.shape[d] for d in res.dofs])
        scaled = shape / shape[np.argmax(np.abs(shape))]
        t4 = measured.get(row["frequency_hz"])
        use = TABLE3_SHAPE_USE[row["row"]]
        rows.append({
            "row": row["row"], "paper_name": row["name"], "paper_hz": row["frequency_hz"],
            "paper_vector": list(row["vector"]), "model_name": mode.name, "model_hz": mode.frequency_hz,
            "frequency_error": abs(mode.frequency_hz - row["frequency_hz"]) / row["frequency_hz"] if row["frequency_hz"] else None,
            "mac": float(mac(np.asarray(row["vector"], dtype=float), shape)[0, 0]),
            "shape_clear": use["clear"], "shape_note": use["reason"],
            "model_shape_scaled": scaled.tolist(),
            "table4_row": t4["row"] if t4 else None,
            "table4_measured_hz": t4["measured_hz"] if t4 else None,
            "model_error_vs_measured": abs(mode.frequency_hz - t4["measured_hz"]) / t4["measured_hz"] if t4 else None,
            "paper_error_vs_measured": t4["printed_error"] if t4 else None,
        })
    return rows


def zg_trend_comparison(params: RigParameters | None = None) -> list[dict]:
    """The rig's two Z_g-dependent modes at Z_g = 0 and 300 mm beside Figs. 10-12's end points.

    The axial-and-torsion and pitch-and-torsion modes are the rig's axial and pitch modes, each
    taken by its identity at each height (X_g = 0), not by its place in frequency.

    Returns
    -------
    list of dict
        One row per printed end point of :data:`ddfs.science.paper.FIGURE_TRENDS`:
        ``{"figure", "mode", "source", "Z_g_m", "paper_hz", "model_hz", "error"}``, error
        |model - paper| / paper. Rows with source "experiment" compare the model with the
        measured end points (the paper's own model misses them by 8-14 %).
    """
    if params is None:
        params = paper_preset()
    rows = []
    for trend in paper.FIGURE_TRENDS:
        for z, f in zip(trend["Z_g_m"], trend["frequency_hz"]):
            model_hz = float(modes(params, Z_g=z, X_g=0.0).by_role(role_of_name(trend["mode"])).frequency_hz)
            rows.append({"figure": trend["figure"], "mode": trend["mode"], "source": trend["source"], "Z_g_m": z,
                         "paper_hz": f, "model_hz": model_hz, "error": abs(model_hz - f) / f})
    return rows
