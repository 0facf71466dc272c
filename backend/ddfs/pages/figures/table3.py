"""The paper's Table 3 beside a rig's model (and Table 4's measurements): one table from the
typed :class:`~ddfs.jobs.kinds.modal_analysis.Table3Row`, shown on the rig page and in the
``modal_analysis`` result alike."""

from __future__ import annotations

from ddfs.jobs.kinds.modal_analysis import Table3Row
from ddfs.pages.figures.spec import Table, column


def table3_table(rows: list[Table3Row], *, id: str = "table3") -> Table:
    """Frequencies in Hz, shapes with their MAC; the errors (fractions in the rows) shown in %."""
    return Table(
        id=id, title="Against the paper's Table 3 (this rig at Z_g = X_g = 0)",
        columns=[column("row", "Row"), column("paper_name", "Paper's name"), column("paper_hz", "Table 3", model=Table3Row, digits=4),
                 column("model_name", "Model's name"), column("model_hz", "Model", model=Table3Row, digits=4),
                 column("frequency_error_percent", "Model vs Table 3", unit="%", digits=3),
                 column("paper_vector", "Table 3's vector (m, rad)"), column("model_shape", "Model's shape (max 1)"),
                 column("mac", "MAC", unit="", digits=3),
                 column("table4_measured_hz", "Measured (Table 4)", model=Table3Row, digits=4),
                 column("model_error_percent", "Model error vs measured", unit="%", digits=3),
                 column("paper_error_percent", "Paper's printed error", unit="%", digits=3)],
        rows=[{**r.model_dump(include={"row", "paper_name", "paper_hz", "model_name", "model_hz", "table4_measured_hz"}),
               "frequency_error_percent": None if r.frequency_error is None else 100 * r.frequency_error,
               "paper_vector": _vector_text(r.paper_vector), "model_shape": _vector_text(r.model_shape_scaled),
               "mac": r.mac,
               "model_error_percent": None if r.model_error_vs_measured is None else 100 * r.model_error_vs_measured,
               "paper_error_percent": None if r.paper_error_vs_measured is None else 100 * r.paper_error_vs_measured}
              for r in rows],
        note="Rows pair by frequency order; Table 4 measured the paper's rig, not this one. MAC over the five DOFs in "
             "Table 3's mixed units; only w_4's printed vector is one the 5-DOF model can produce at Z_g = 0 "
             "(docs/paper-notes.md, section 6).")


def _vector_text(values: list[float]) -> str:
    """A mode vector as Table 3 prints it, e.g. "[1, -1, 0, -0.55, 0]" (two decimals)."""
    return "[" + ", ".join(f"{v:.2f}".rstrip("0").rstrip(".") if abs(v) >= 0.005 else "0" for v in values) + "]"
