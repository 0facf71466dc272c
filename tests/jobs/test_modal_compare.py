"""modal_compare end to end: a virtual-bench hammer campaign of a known rig uploaded through the
API, compared with the true rig, a perturbed revision of it, and a model updated on part of it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ddfs.ingest.writers import write_measurement
from ddfs.science.dynamics import modes
from ddfs.science.virtual_bench import hammer_test
from ddfs.science.virtual_bench.record import jsonable
from ddfs.jobs.runner import execute_job
from tests.api.helpers import run_job
from tests.science.dynamics.rigs import rig
from tests.tolerances import COMPARE_EXACT_RTOL, COMPARE_HAMMER_RTOL, COMPARE_OVERLAY_DIGITS_RTOL, MODAL_HAMMER_FREQUENCY_RTOL

TRUTH = rig()
CONFIGS = ((0.0, 0.0), (0.15, TRUTH.L / 4), (0.3, TRUTH.L / 2))
PERTURB = {"k_e1": TRUTH.k_e1 * 1.25, "k_bx": TRUTH.k_bx * 0.8}


def hammer_uff_files(rig, configs, out, seed: int) -> list[tuple]:
    """(path, meta) of UFF files of c1.y and c1.z impacts of ``rig`` at each (Z_g, X_g)."""
    rng = np.random.default_rng(seed)
    files = []
    for z, x in configs:
        for hit in ("c1.y", "c1.z"):
            rec = hammer_test(rig, rng, hit=hit, Z_g=z, X_g=x, double_hit=False, pulse_duration_s=1.5e-3)
            path = out / f"{rec.name}.uff"
            write_measurement(rec.measurement, path, "uff")
            files.append((path, jsonable(rec.meta)))
    return files


@pytest.fixture(scope="module")
def hammer_files(tmp_path_factory):
    """The three configurations' impact files (written once per module)."""
    return hammer_uff_files(TRUTH, CONFIGS, tmp_path_factory.mktemp("hammer"), seed=17)


def _campaign(client, hammer_files):
    rig_out = client.post("/api/v1/rigs", json={"name": "bench truth", "parameters": TRUTH.to_dict()}).json()
    ids = []
    for path, meta in hammer_files:
        r = client.post("/api/v1/datasets", data={"kind": "hammer", "rig_id": rig_out["id"], "meta": json.dumps(meta)},
                        files={"file": (path.name, path.read_bytes())})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    r = client.patch(f"/api/v1/rigs/{rig_out['id']}", json={"parameters": {**TRUTH.to_dict(), **PERTURB}})
    assert r.status_code == 200, r.text
    return rig_out["id"], ids


EXTRACT = {"f_min": 20.0, "f_max": 450.0, "frf": {"block_length_s": 1.0}}


def test_true_revision_matches_and_perturbed_revision_misses_by_the_expected_error(client, db, hammer_files):
    rig_id, ids = _campaign(client, hammer_files)
    job = run_job(client, db[1], **{"kind": "modal_compare", "rig_id": rig_id, "dataset_ids": ids,
                            "params": {"revisions": [1], "extract": EXTRACT, "trend_points": 50}})
    res = job["result"]
    assert job["rig_revision"] == 2
    summary = {(s["model"], s["revision"]): s for s in res["summary"]}
    truth_rows = [r for r in res["rows"] if r["model"] == "paper" and r["revision"] == 1]
    assert len(truth_rows) >= 3 * len(CONFIGS)  # the pitch and both torsion modes at least, per configuration
    assert summary[("paper", 1)]["max_error"] < MODAL_HAMMER_FREQUENCY_RTOL
    # the perturbed revision: its error at each measured mode is its own model's departure from the truth
    perturbed = TRUTH.with_changes(**PERTURB)
    for row in (r for r in res["rows"] if r["model"] == "paper" and r["revision"] == 2):
        f_true = next(t["model_hz"] for t in truth_rows if t["Z_g"] == row["Z_g"] and t["X_g"] == row["X_g"] and t["mode"] == row["mode"])
        f_pert = modes(perturbed, Z_g=row["Z_g"], X_g=row["X_g"]).frequencies_hz
        assert np.min(np.abs(f_pert - row["model_hz"])) < COMPARE_EXACT_RTOL * row["model_hz"]
        assert row["relative_error"] == pytest.approx(abs(row["model_hz"] - f_true) / f_true, abs=COMPARE_HAMMER_RTOL)
    assert summary[("paper", 2)]["max_error"] > 0.03
    assert {p["method"] for p in res["pairings"] if p["model"] == "paper"} == {"mac"}
    assert {("two_dof", 1), ("two_dof", 2)} <= set(summary)
    assert {t["axis"] for t in res["trends"]} == {"Z_g", "X_g"}
    assert len(res["frf_overlays"]) == len(CONFIGS)  # one per configuration: the y hit's driving point
    assert {(o["input"], o["output"]) for o in res["frf_overlays"]} == {("c1.y", "c1.y")}
    ov = res["frf_overlays"][0]
    assert len(ov["models"]) == 4 and ov["unit"] == "m/(N s^2)"
    assert len(ov["measured_re"]) == len(ov["frequency_hz"]) == len(ov["models"][0]["re"])
    views = client.get(f"/api/v1/jobs/{job['id']}/figures").json()
    figures = {f["id"] for f in views["figures"]}
    assert {"trend_Z_g_X_g_0", "trend_X_g_Z_g_300", f"frf_{ids[0]}", "mac_0_0"} <= figures
    assert views["tables"][0]["id"] == "summary" and {"table4_paper_1", "table4_two_dof_2"} <= {t["id"] for t in views["tables"]}


def test_held_out_prediction_of_the_true_structure_is_near_zero(client, db, hammer_files):
    rig_id, ids = _campaign(client, hammer_files)
    job = run_job(client, db[1], **{"kind": "modal_compare", "rig_id": rig_id, "dataset_ids": ids, "params": {
        "models": ["paper"], "extract": EXTRACT, "trend_points": 0, "n_starts": 4,
        "fit_on": [{"Z_g": z, "X_g": x} for z, x in CONFIGS[:2]]}})
    pred = job["result"]["prediction"]
    after = {s["fitted"]: s for s in pred["summary"] if s["stage"] == "after"}
    before = {s["fitted"]: s for s in pred["summary"] if s["stage"] == "before"}
    assert before[False]["max_error"] > 0.03
    assert after[True]["max_error"] < MODAL_HAMMER_FREQUENCY_RTOL
    assert after[False]["max_error"] < MODAL_HAMMER_FREQUENCY_RTOL  # held out: the 300 mm configuration
    assert pred["fit_on"] == [{"Z_g": z, "X_g": x} for z, x in CONFIGS[:2]]
    tables = {t["id"] for t in client.get(f"/api/v1/jobs/{job['id']}/figures").json()["tables"]}
    assert {"prediction_summary", "prediction_rows", "prediction_parameters"} <= tables


def test_bad_inputs_fail_with_a_reason(client, db, hammer_files):
    rig_id, ids = _campaign(client, hammer_files)
    r = client.post("/api/v1/jobs", json={"kind": "modal_compare", "rig_id": rig_id, "dataset_ids": ids[:1],
                                          "params": {"revisions": [9], "extract": EXTRACT}})
    assert r.status_code == 202
    execute_job(db[1], r.json()["id"], worker_id="test", heartbeat_s=None)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert job["status"] == "failed" and "no revision 9" in job["error"]
    r = client.post("/api/v1/jobs", json={"kind": "modal_compare", "rig_id": rig_id, "dataset_ids": ids,
                                          "params": {"fit_on": [{"Z_g": 0.07, "X_g": 0.0}], "extract": EXTRACT, "trend_points": 0}})
    execute_job(db[1], r.json()["id"], worker_id="test", heartbeat_s=None)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert job["status"] == "failed" and "not among the measured" in job["error"]


def test_each_measured_frequency_carries_its_spread_from_the_extraction(client, db, hammer_files):
    """The uncertainty the pages draw as an error bar: each row's measured_std_hz is the spread
    over the stable orders that modal_extract reported for that very mode (read here through
    modal_extract_job_ids, so the two are the same extraction)."""
    rig_id, ids = _campaign(client, hammer_files)
    extract = run_job(client, db[1], kind="modal_extract", rig_id=rig_id, dataset_ids=ids[:1], params=EXTRACT)
    spread = {m["frequency_hz"]: m["frequency_std_hz"] for m in extract["result"]["modes"]}
    assert spread and all(s is not None and s >= 0 for s in spread.values())
    job = run_job(client, db[1], kind="modal_compare", rig_id=rig_id,
                  params={"models": ["paper"], "modal_extract_job_ids": [extract["id"]], "trend_points": 0})
    rows = job["result"]["rows"]
    assert rows and {r["measured_hz"] for r in rows} <= set(spread)
    for r in rows:
        assert r["measured_std_hz"] == spread[r["measured_hz"]]
    # the extraction's candidates are not measured modes: none of them is compared
    candidates = {c["frequency_hz"] for c in extract["result"]["candidates"]}
    assert not candidates & {r["measured_hz"] for r in rows}
    # a floor no identified shape reaches: nothing is paired, and the job says so (not "max error 0.0 %")
    strict = run_job(client, db[1], kind="modal_compare", rig_id=rig_id,
                     params={"models": ["paper"], "modal_extract_job_ids": [extract["id"]], "trend_points": 0, "mac_floor": 1.0})
    summary = strict["result"]["summary"][0]
    assert summary["n"] == 0 and summary["max_error"] is None and summary["unpaired"] == len(rows)
    assert "no measured mode paired" in strict["message"] and "max error" not in strict["message"]
    assert all(r["model_hz"] is None and "below the floor 1" in r["unpaired_reason"] for r in strict["result"]["rows"])
    assert any("unpaired" in n for n in strict["result"]["notes"])


def test_an_overlay_leaves_out_a_model_without_the_point_and_says_so():
    """A pitch (theta_gx) driving point: the 5-DOF model draws it, the 2-DOF model has no such DOF
    and is left out with a note naming it (no error is swallowed: any other failure propagates)."""
    from ddfs.jobs.context import InputDataset
    from ddfs.jobs.kinds.modal_compare import _OverlayInput, _overlay
    from ddfs.science.comparison import ModelCase
    from ddfs.science.dynamics import frf
    from ddfs.science.identification.frf_estimate import FrfEstimate
    from ddfs.science.measurement import Measurement

    f = np.arange(0.0, 501.0, 1.0)
    H = frf(TRUTH, input="theta_gx", output="theta_gx", frequency_hz=f, quantity="accelerance")
    est = FrfEstimate(f, H[None, None, :], np.ones((1, 1, f.size)), np.ones((1, f.size)), "H1", 5, ("force",), ("acc_pitch",))
    ds = InputDataset(7, "hammer", "pitch hit", {"hit": "theta_gx", "response_dofs": {"acc_pitch": "theta_gx"}},
                      Measurement.from_arrays({"time": [0.0, 1.0]}))
    notes: list[str] = []
    cases = [ModelCase(TRUTH, "paper", 1), ModelCase(TRUTH, "two_dof", 1)]
    ov = _overlay(_OverlayInput(ds, est, (TRUTH.Z_g, TRUTH.X_g), []), cases, (20.0, 450.0), notes)
    assert [m["model"] for m in ov["models"]] == ["paper"]
    assert notes == ["FRF overlay of dataset 7: the two_dof r1 model has no point theta_gx; not drawn"]
    drawn = np.asarray(ov["models"][0]["re"]) + 1j * np.asarray(ov["models"][0]["im"])
    exact = np.interp(ov["frequency_hz"], f, H.real) + 1j * np.interp(ov["frequency_hz"], f, H.imag)
    np.testing.assert_allclose(drawn, exact, rtol=COMPARE_OVERLAY_DIGITS_RTOL)
