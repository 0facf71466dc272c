"""``ddfs paper``: the paper's printed tables beside DDFS Lab's numbers, checked cell by cell."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ddfs.science import paper
from ddfs.science.dynamics import modes
from ddfs.services.paper import paper_rigs
from tests.tolerances import COMPARE_PAPER_CELL_RTOL


def _ddfs_paper(fmt: str) -> str:
    r = subprocess.run([sys.executable, "-m", "ddfs.cli", "paper", "--format", fmt], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.fixture(scope="module")
def output():
    return json.loads(_ddfs_paper("json"))


def _printed_rows():
    """Every printed cell the command must show: (table, row label, column key, value)."""
    cells = [("Table 3", r["row"], "Natural frequency", r["frequency_hz"]) for r in paper.TABLE3]
    cells += [("Table 4", r["row"], "Prediction natural frequency", r["predicted_hz"]) for r in paper.TABLE4]
    cells += [("Table 4", r["row"], "Relative error", r["printed_error"]) for r in paper.TABLE4]
    cells += [("Figs. 10-12", f"{t['mode']}, {t['source']}", f"Z_g = {1e3 * z:.0f} mm", f)
              for t in paper.FIGURE_TRENDS for z, f in zip(t["Z_g_m"], t["frequency_hz"])]
    for r in paper.TABLE5:
        label = f"{r['l2_minus_l1']}, Z_g = {r['Z_g_mm']} mm"
        cells += [("Table 5", label, "Maximum simulation theta_gx", r["simulated_deg"]),
                  ("Table 5", label, "Maximum experiment theta_gx", r["measured_deg"]), ("Table 5", label, "Relative error", r["printed_error"])]
    for r in paper.TABLE5_VARIATION:
        cells += [("Table 5", r["row"], "Maximum simulation theta_gx", r["simulated_deg"]),
                  ("Table 5", r["row"], "Maximum experiment theta_gx", r["measured_deg"]), ("Table 5", r["row"], "Relative error", r["printed_error"])]
    for r in paper.TABLE6:
        cells += [("Table 6", r["row"], "Experimental results", r["experiment_um"]), ("Table 6", r["row"], "Proposed DCG model", r["proposed_um"]),
                  ("Table 6", r["row"], "Relative error (proposed)", r["proposed_error"]),
                  ("Table 6", r["row"], "Normal 2-DOF model", r["two_dof_um"]), ("Table 6", r["row"], "Relative error (2-DOF)", r["two_dof_error"])]
    for r in paper.TABLE7:
        cells += [("Table 7", r["row"], "NCCSMC", r["nccsmc_um"]), ("Table 7", r["row"], "Dynamic model-based CCSMC", r["ccsmc_um"])]
    return cells


def test_every_printed_cell_is_shown_with_the_papers_value_for_every_rig(output):
    rigs = [name for name, _ in paper_rigs()]
    assert [r["name"] for r in output["rigs"]] == rigs
    for rig in rigs:
        shown = {(t["table"], c["row"], c["column"]): c for t in output["tables"] if t["rig"] == rig for c in t["cells"]}
        for table, row, column, value in _printed_rows():
            cell = shown[(table, row, column)]
            assert cell["printed"] == value, (rig, table, row, column)
            if cell["computed"] is not None and value != 0:
                assert cell["relative_difference"] == pytest.approx((cell["computed"] - value) / value, rel=COMPARE_PAPER_CELL_RTOL)
        for t in output["tables"]:
            if t["rig"] == rig:
                assert t["summary"].endswith(".")


def test_computed_cells_are_the_models_numbers(output):
    for name, params in paper_rigs():
        res = modes(params, Z_g=0.0, X_g=0.0)
        t3 = next(t for t in output["tables"] if t["table"] == "Table 3" and t["rig"] == name)
        freqs = [c["computed"] for c in t3["cells"] if c["column"] == "Natural frequency"]
        # abs 0: the rigid-body mode is deflated exactly (dynamics/modal.py), 0.0 Hz on both sides
        assert freqs == pytest.approx(res.frequencies_hz.tolist(), rel=COMPARE_PAPER_CELL_RTOL, abs=0)
        t4 = next(t for t in output["tables"] if t["table"] == "Table 4" and t["rig"] == name)
        for row in paper.TABLE4:
            f = next(c["computed"] for c in t4["cells"] if c["row"] == row["row"] and c["column"] == "Prediction natural frequency")
            err = next(c["computed"] for c in t4["cells"] if c["row"] == row["row"] and c["column"] == "Relative error")
            assert err == pytest.approx(abs(f - row["measured_hz"]) / row["measured_hz"], rel=COMPARE_PAPER_CELL_RTOL)
        # printed errors recomputed from printed values sit in a column of their own (no model in
        # them); the computed column holds the simulation's own error against the printed measurement
        t5 = next(t for t in output["tables"] if t["table"] == "Table 5" and t["rig"] == name)
        first = next(c for c in t5["cells"] if c["row"] == "0, Z_g = 0 mm" and c["column"] == "Relative error")
        assert first["recomputed"] == pytest.approx(abs(1.06e-3 - 1.1e-3) / 1.1e-3, rel=COMPARE_PAPER_CELL_RTOL)
        simulated = next(c["computed"] for c in t5["cells"] if c["row"] == "0, Z_g = 0 mm" and c["column"] == "Maximum simulation theta_gx")
        assert first["computed"] == pytest.approx(abs(simulated - 1.1e-3) / 1.1e-3, rel=COMPARE_PAPER_CELL_RTOL)
        t6 = next(t for t in output["tables"] if t["table"] == "Table 6" and t["rig"] == name)
        for c in t6["cells"]:
            if c["column"] == "Proposed DCG model":
                assert c["ratio"] == pytest.approx(c["computed"] / c["printed"], rel=COMPARE_PAPER_CELL_RTOL)
                assert c["recomputed"] is None


def test_zg0_prediction_is_reported_beside_the_papers_own_error(output):
    for p in output["predictions"]:
        by = {pt["mode"]: pt for pt in p["points"]}
        assert by["axial and torsion"]["measured_hz"] == 112.9 and by["pitch and torsion"]["measured_hz"] == 361.7
        assert round(100 * by["axial and torsion"]["paper_model_error"], 1) == 9.6
        assert round(100 * by["pitch and torsion"]["paper_model_error"], 1) == 10.0
        assert any(u["parameter"] == "J_gx" for u in p["undetermined"])


def test_text_and_csv_forms():
    text = _ddfs_paper("text")
    for title in ("Table 3", "Table 4", "Figs. 10-12", "Table 5", "Table 6", "Table 7", "Not in the paper"):
        assert title in text
    assert "error 9.6 %" in text and "error 10.0 %" in text
    lines = _ddfs_paper("csv").splitlines()
    assert lines[0] == "table,rig,row,column,unit,printed,computed,relative_difference,ratio,recomputed_from_printed,note"
    assert len(lines) - 1 == len(paper_rigs()) * len(_printed_rows()) + len(paper_rigs()) * 5  # + Table 3's MAC cells


def test_tables_5_to_7_are_simulated_with_the_closed_loop_core(output):
    for t in output["tables"]:
        if t["table"] not in ("Table 5", "Table 6", "Table 7"):
            continue
        model_cells = [c for c in t["cells"] if c["column"] in ("Maximum simulation theta_gx", "Proposed DCG model", "Normal 2-DOF model",
                                                                 "NCCSMC", "Dynamic model-based CCSMC")]
        assert model_cells and all(c["computed"] is not None for c in model_cells), t["table"]
        if t["table"] == "Table 5":
            # eq. 3: the drive forces pitch the stage only through Z_g, so the model's pitch error is 0 there
            at_zero = [c["computed"] for c in model_cells if c["row"].endswith("Z_g = 0 mm")]
            assert at_zero and max(at_zero) == 0.0
            raised = {c["row"]: c["computed"] for c in model_cells if "Z_g = 300 mm" in c["row"] or "Z_g = 150 mm" in c["row"]}
            assert all(raised[f"{x}, Z_g = 300 mm"] > raised[f"{x}, Z_g = 150 mm"] > 0 for x in ("0", "0.25L", "L"))


def test_tables_5_to_7_say_they_are_not_reproduced_and_why(output):
    for t in output["tables"]:
        if t["table"] in ("Table 5", "Table 6", "Table 7"):
            assert t["summary"].startswith("Not reproduced.") or "Not reproduced." in t["summary"], t["table"]
            assert "gives no gains" not in t["summary"] and "which it does not give" not in t["summary"]
    t5 = next(t for t in output["tables"] if t["table"] == "Table 5")
    assert "18.5 urad" in t5["summary"]  # the printed 1.06e-3 deg at Z_g = 0, the guideway's angle


def test_the_calibration_reports_its_fitted_sources_and_every_cell_before_and_after():
    cals = json.loads(subprocess.run([sys.executable, "-m", "ddfs.cli", "paper", "--calibration", "--format", "json"],
                                     capture_output=True, text=True, timeout=600, check=True).stdout)
    by = {c["table"]: c for c in cals}
    assert set(by) == {"Table 5", "Table 6", "Table 7"}
    assert set(by["Table 5"]["sources"]) == {"guideway_urad", "k_bz_lower_by"}
    assert set(by["Table 6"]["sources"]) == {"lead_difference_um_per_m", "periodic_um"}
    assert set(by["Table 7"]["sources"]) == {"design_friction"}
    assert [c["printed"] for c in by["Table 5"]["cells"]] == [r["measured_deg"] for r in paper.TABLE5]
    assert [c["printed"] for c in by["Table 6"]["cells"]] == [r["experiment_um"] for r in paper.TABLE6]
    for cal in cals:
        assert cal["summary"].endswith(".") and all(c["before"] is not None and c["after"] is not None for c in cal["cells"])
