"""The paper's Table 3 beside a rig's model (and Table 4's measurements): one table from the
typed :class:`~ddfs.jobs.kinds.modal_analysis.Table3Row`, shown on the rig page and in the
``modal_analysis`` result alike."""

from __future__ import annotations

from ddfs.jobs.kinds.modal_analysis import Table3Row
from ddfs.pages.figures.numbers import cell, percent, significant
from ddfs.pages.figures.spec import Table, column


def table3_table(rows: list[Table3Row], *, id: str = "table3") -> Table:
    """Frequencies in Hz, shapes with their MAC; the errors (fractions in the rows) shown in %.

    Three things are compared, and each column says which: Table 3 (the paper's model at Z_g = 0)
    against this rig's model, and both against Table 4 (the hammer test of the paper's rig). Table 4
    names its rows in its own words (it calls Table 3's 317.2 Hz "high-order torsion" "Pitch"), so
    its row is shown by its own name, paired by the predicted frequency it repeats from Table 3."""
    return Table(
        id=id, title="Against the paper's Table 3 (this rig at Z_g = X_g = 0) and Table 4's measurements",
        columns=[column("row", "Table 3 row"), column("paper_name", "Table 3's name"),
                 column("paper_hz", "Table 3 (paper's model)", model=Table3Row),
                 column("model_name", "This rig's mode"), column("model_hz", "This rig's model", model=Table3Row),
                 column("frequency_error_percent", "This rig vs Table 3", unit="%"),
                 column("paper_vector", "Table 3's vector (m, rad)"), column("model_shape", "This rig's shape (max 1)"),
                 column("mac", "MAC (Table 3's vector, this rig's shape)", unit=""),
                 column("table4_row", "Table 4 row (same predicted Hz)"),
                 column("table4_measured_hz", "Table 4 measured (paper's rig)", model=Table3Row),
                 column("model_error_percent", "This rig vs Table 4 measured", unit="%"),
                 column("paper_error_percent", "Paper's model vs Table 4 measured (printed)", unit="%")],
        rows=[{"row": r.row, "paper_name": r.paper_name, "paper_hz": cell(r.paper_hz), "model_name": r.model_name,
               "model_hz": cell(r.model_hz), "frequency_error_percent": percent(r.frequency_error),
               "paper_vector": _vector_text(r.paper_vector), "model_shape": _vector_text(r.model_shape_scaled),
               "mac": cell(r.mac, significant(r.mac, 3)),
               "table4_row": None if r.table4_row is None else f"{r.table4_row}{'' if r.table4_row.lower() == r.paper_name.lower() else ' (its name)'}",
               "table4_measured_hz": cell(r.table4_measured_hz),
               "model_error_percent": percent(r.model_error_vs_measured), "paper_error_percent": percent(r.paper_error_vs_measured)}
              for r in rows],
        note="Table 3 rows pair with this rig's mode of the identity the paper's name gives them (pitch: the mode with the "
             "largest pitch share, wherever it lies in frequency), and with Table 4's rows by the predicted frequency "
             "Table 4 repeats from Table 3 (Table 4 calls the 317.2 Hz mode \"Pitch\", Table 3 \"high-order torsion\"). Table 4 "
             "measured the paper's rig, not this one. Errors are |a - b| / b in %. MAC over the five DOFs in Table 3's mixed "
             "units; only w_4's printed vector is one the 5-DOF model can produce at Z_g = 0 (docs/paper-notes.md, section 6).")


def _vector_text(values: list[float]) -> str:
    """A mode vector as Table 3 prints it, e.g. "[1, -1, 0, -0.55, 0]" (two decimals)."""
    return "[" + ", ".join(f"{v:.2f}".rstrip("0").rstrip(".") if abs(v) >= 0.005 else "0" for v in values) + "]"
