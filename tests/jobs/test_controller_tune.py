"""``controller_tune`` end to end: the design model built from a friction_fit and a
mass_identify job on the rig's revision, the tuning run by the real runner, the result typed,
its page (Pareto front and per-configuration bars first), the gain export as JSON and CSV, and
bad input refused (422) before anything is stored."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from ddfs.jobs.runner import execute_job
from ddfs.science.virtual_bench import accel_run, friction_plateau_run, sync_error_run
from tests.api.helpers import upload_ok
from tests.jobs.test_submission import _reference_csv
from tests.tolerances import CONTROL_COUNTED_PERIODS_ABS, ROUND_OFF_RTOL
from tests.jobs.test_simulation_kinds import _rig, _run, _submit, _upload_record, _views

SMALL = {"duration_s": 0.4, "X_g_values": [0.0, 0.4], "Z_g_values": [0.3], "tuned_gains": ["lambda", "phi"],
         "popsize": 3, "maxiter": 2, "seed": 4}


def test_a_tuning_on_the_identified_design_model_with_its_page_and_export(client, db, tmp_path):
    rig = _rig(client)
    rng = np.random.default_rng(28)
    friction = _upload_record(client, rig["id"], friction_plateau_run(_params(client, rig), rng), tmp_path)
    accel = _upload_record(client, rig["id"], accel_run(_params(client, rig), rng), tmp_path)
    ff = _run(client, db, "friction_fit", rig["id"], dataset_ids=[friction])
    mi = _run(client, db, "mass_identify", rig["id"], {"friction": ff["result"]["axes"]}, dataset_ids=[accel])
    params = {**SMALL, "design_model": {"rig_revision": rig["revision"], "friction_fit_job_id": ff["id"],
                                        "mass_identify_job_id": mi["id"], "plant": "rig"}, "plant_variants": 1}
    job = _run(client, db, "controller_tune", rig["id"], params)
    plant = _params(client, rig)
    r = job["result"]
    # provenance of every number of the design model
    by = {v["parameter"]: v for v in r["design_model"]["values"]}
    assert by["friction.y1.F_C"]["source"] == f"friction_fit job {ff['id']}"
    assert by["friction.y1.F_C"]["value"] == ff["result"]["axes"]["y1"]["F_C"] and by["friction.y1.F_C"]["unit"] == "N"
    assert by["friction.y1.F_C"]["stderr"] == ff["result"]["axes"]["y1"]["stderr"]["F_C"]
    assert by["m_y1"]["source"].startswith(f"mass_identify job {mi['id']}") and by["m_y1"]["unit"] == "kg"
    share = mi["result"]["stage_share"]["m_y1"]
    assert by["m_y1"]["value"] == pytest.approx(mi["result"]["m_y1"] - share - mi["result"]["reflected_drive_mass"]["m_y1"], rel=ROUND_OFF_RTOL)
    assert by["k_e1"]["source"] == f"rig {rig['id']} revision {rig['revision']}"
    # the tuning: two configurations, the gains searched with their units
    # the two configurations on the plant and on one variant drawn from the identified values' standard errors
    assert [(c["X_g"], c["Z_g"], c["variant"]) for c in r["configurations"]] == [(0.0, 0.3, 0), (0.4, 0.3, 0), (0.0, 0.3, 1), (0.4, 0.3, 1)]
    assert r["configurations"][2]["default"]["sync_max"] != r["configurations"][0]["default"]["sync_max"]
    gains = {g["name"]: g for g in r["gains"]}
    assert gains["lambda"]["tuned"] and gains["lambda"]["unit"] == "1/s" and not gains["kappa"]["tuned"]
    assert gains["lambda"]["lower"] == pytest.approx(gains["lambda"]["default"] / 4, rel=ROUND_OFF_RTOL)
    assert r["tuned_worst"]["sync_max"] <= r["default_worst"]["sync_max"]
    assert r["tuned_worst"]["feasible"] and r["constraints"]["current_limit_a"] == pytest.approx(
        10.0 * min(plant.motors["y1"].k_a, plant.motors["y2"].k_a), rel=ROUND_OFF_RTOL)  # Table 2: ±10 V × k_a
    assert r["optimiser"]["seed"] == 4 and r["optimiser"]["runs"] == r["optimiser"]["gain_sets"] * 4
    assert [s["gain"] for s in r["sensitivity"]] == ["lambda", "phi"]
    assert {f["against"] for f in r["pareto"]} == {"tracking_max", "current_rms"}
    # the page: the Pareto front and the bars first, the comparison table with units
    views = _views(client, job["id"])
    assert [f["id"] for f in views["figures"]][:2] == ["pareto_tracking_max", "configurations"]
    assert views["figures"][0]["figure"]["layout"]["yaxis"]["title"]["text"] == "worst-case max synchronous error (µm)"
    tables = {t["id"]: t for t in views["tables"]}
    assert views["tables"][0]["id"] == "default_vs_tuned" and tables["default_vs_tuned"]["rows"][-1]["config"] == "worst case"
    assert any("Worst case over the 2 configurations x 2 plants" in n for n in views["notes"])
    # the buttons: the tuned gains in a simulate and a controller_compare job at the worst configuration
    acts = {a["id"]: a for a in views["actions"]}
    assert set(acts) == {"simulate_tuned", "compare_tuned"}
    sim_body = acts["simulate_tuned"]["body"]
    assert sim_body["params"]["gains"] == r["tuned_gains"] and sim_body["params"]["X_g"] in (0.0, 0.4)
    assert "not simulate parameters" in acts["simulate_tuned"]["description"]
    for action in acts.values():
        made = client.post(action["href"], json=action["body"])
        assert made.status_code == 202, made.text
        assert made.json()["params"]["Z_g"] == 0.3
    assert _run(client, db, "simulate", rig["id"], sim_body["params"])["result"]["gains"]["lambda"] == r["tuned_gains"]["lambda"]
    # the export: JSON in the result, CSV through the tables endpoint, every digit
    export = {e["parameter"]: e for e in r["export"]["parameters"]}
    assert export["dt"]["value"] == 1e-4 and export["dt"]["unit"] == "s"
    assert export["lambda"]["value"] == r["tuned_gains"]["lambda"] and export["k_e1"]["group"] == "design_model"
    text = client.get(f"/api/v1/jobs/{job['id']}/tables/gain_export.csv")
    assert text.status_code == 200
    rows = list(csv.reader(io.StringIO(text.text)))
    lam = next(row for row in rows if row and row[0] == "lambda")
    assert float(lam[1]) == r["tuned_gains"]["lambda"]


def _params(client, rig):
    from ddfs.science.rig import RigParameters

    return RigParameters.from_dict(client.get(f"/api/v1/rigs/{rig['id']}").json()["parameters"])


@pytest.mark.parametrize("params, field", [
    ({"tuned_gains": ["K_v"]}, "tuned_gains"),
    ({"bounds": {"lambda": [10.0, 1.0]}}, "bounds"),
    ({"bounds": {"kappa": [1.0, 2.0]}, "tuned_gains": ["lambda"]}, "bounds"),
    ({"X_g": 0.1}, "X_g"),
    ({"popsize": 1000}, "popsize"),
    ({"design_model": {"plant": "other"}}, "design_model"),
])
def test_bad_tuning_parameters_are_refused_and_nothing_is_stored(client, db, params, field):
    rig = _rig(client)
    before = client.get("/api/v1/jobs").json()["total"]
    r = _submit(client, "controller_tune", rig["id"], params)
    assert r.status_code == 422, r.text
    assert field in r.text
    assert client.get("/api/v1/jobs").json()["total"] == before


def test_a_design_model_from_a_job_of_another_kind_fails_the_job_saying_so(client, db):
    rig = _rig(client)
    other = _run(client, db, "controller_compare", rig["id"], {"duration_s": 0.1, "controllers": ["pid"]})
    job = _run(client, db, "controller_tune", rig["id"], {**SMALL, "design_model": {"friction_fit_job_id": other["id"]}},
               status="failed")
    assert f"job {other['id']} is not a friction_fit result" in job["error"]
    job = _run(client, db, "controller_tune", rig["id"], {**SMALL, "plant_variants": 2}, status="failed")
    assert "plant_variants need identified values with standard errors" in job["error"]


def test_the_rigs_measured_sync_error_runs_against_the_predictions_at_their_configurations(client, db, tmp_path):
    """A tuning takes the rig's uploaded sync_error runs (a simulate run, derived, is left out
    and refused when named) and puts each against the closed loop predicted at its X_g, Z_g on
    its own reference, with the default and the tuned gains; without one it says so."""
    rig = _rig(client)
    truth = _params(client, rig)
    derived = _run(client, db, "simulate", rig["id"], {"duration_s": 0.1, "X_g": 0.0, "Z_g": 0.3})["output_dataset_ids"][0]
    alone = _run(client, db, "controller_tune", rig["id"], SMALL)
    assert alone["dataset_ids"] == [] and alone["result"]["measured"]["rows"] == []
    assert "No measured sync_error run" in alone["result"]["measured"]["note"]
    views = _views(client, alone["id"])
    assert "measured" not in [f["id"] for f in views["figures"]]
    assert any("No measured sync_error run" in n for n in views["notes"])

    # at the rig's Z_g, which sync_compare (below) keeps
    records = [sync_error_run(truth, np.random.default_rng(k), X_g=x, duration_s=0.4, controller="ccsmc")
               for k, x in enumerate((0.0, 0.4))]
    ids = [_upload_record(client, rig["id"], rec, tmp_path) for rec in records]
    refused = _submit(client, "controller_tune", rig["id"], SMALL, dataset_ids=[derived])
    assert refused.status_code == 422 and f"dataset {derived} is made by job" in refused.text
    job = _run(client, db, "controller_tune", rig["id"], SMALL)
    assert job["dataset_ids"] == ids
    r = job["result"]
    rows = r["measured"]["rows"]
    assert [(m["dataset_id"], m["X_g"], m["Z_g"]) for m in rows] == [(ids[0], 0.0, truth.Z_g), (ids[1], 0.4, truth.Z_g)]
    for m, rec in zip(rows, records):
        assert m["measured_sync_max"] == float(np.max(np.abs(rec.measurement["y2"] - rec.measurement["y1"])))
        assert m["measured_controller"] == "ccsmc" and m["trajectory"] == "the run's own reference (y1_ref, y2_ref)"
        assert not m["trajectory_assumed"] and not m["Z_g_assumed"]
        assert m["default_sync_max"] > 0 and m["tuned_sync_max"] > 0
        assert m["default_error"] == abs(m["default_sync_max"] - m["measured_sync_max"]) / m["measured_sync_max"]
    # the default gains' prediction is sync_compare's 5-DOF one of the same run (its reference, the gains, the plant)
    compared = _run(client, db, "sync_compare", rig["id"], {}, dataset_ids=ids)["result"]["rows"]
    paper = {c["dataset_id"]: c["paper"] for c in compared if c["statistic"] == "max"}
    for m in rows:
        assert m["default_sync_max"] == pytest.approx(paper[m["dataset_id"]], rel=ROUND_OFF_RTOL, abs=0)
    views = _views(client, job["id"])
    assert [f["id"] for f in views["figures"]][:3] == ["pareto_tracking_max", "configurations", "measured"]
    assert views["figures"][2]["figure"]["layout"]["yaxis"]["title"]["text"] == "maximum synchronous error (µm)"
    table = {t["id"]: t for t in views["tables"]}["measured_vs_predicted"]
    assert [row["dataset"]["value"] for row in table["rows"]] == ids


def test_measured_runs_without_a_configuration_to_predict_at_are_passed_over_saying_why(client, db):
    """A measured sync_error run without a numeric meta.X_g, or with one beyond L/2, is read but
    not compared: the result names it and why."""
    rig = _rig(client)
    half = _params(client, rig).L / 2
    no_x = upload_ok(client, _reference_csv(0.4), kind="sync_error", filename="no-x.csv", rig_id=str(rig["id"]))
    far = upload_ok(client, _reference_csv(0.4), kind="sync_error", filename="far.csv", rig_id=str(rig["id"]),
                    meta=json.dumps({"X_g": 1.25 * half}))
    job = _run(client, db, "controller_tune", rig["id"], SMALL)
    assert job["dataset_ids"] == [no_x["id"], far["id"]]
    measured = job["result"]["measured"]
    assert measured["rows"] == []
    assert measured["skipped"] == [
        f"dataset {no_x['id']} ({no_x['name']}): no finite numeric meta.X_g, the configuration to predict",
        f"dataset {far['id']} ({far['name']}): meta.X_g {1.25 * half:g} m is beyond L/2 = {half:g} m"]


def test_the_cost_counts_the_reference_the_job_builds_for_a_measured_run():
    """The cost at submission (the dataset's channel ranges and meta) and the job (its measurement)
    choose a measured run's reference by one rule: its own y1_ref, y2_ref, else the sinusoid its meta
    names, else the tuning's; the cost counts the control periods that reference holds."""
    from ddfs.jobs.context import InputDataset
    from ddfs.jobs.kinds import controller_tune as kind
    from ddfs.jobs.registry import InputSize
    from ddfs.science import control
    from ddfs.science.measurement import Measurement

    p = kind.ControllerTuneParams(**SMALL)
    tuning = control.sinusoid(duration_s=p.duration_s, dt=p.dt_s)
    t = np.linspace(0.0, 0.3, 301)
    scales = {"time": t, "y1": 1e-2 * t, "y2": 1e-2 * t}
    own = {**scales, "y1_ref": 1e-2 * t, "y2_ref": 1e-2 * t}
    sine = {"amplitude_m": 0.02, "peak_velocity": 0.05}  # 2.5 s: longer than the record and the tuning's 0.4 s
    for channels, meta, said in ((own, sine, "the run's own reference"), (scales, sine, "the sinusoid its meta names"),
                                 (scales, {}, "assumed: the tuning's trajectory")):
        meta = {"X_g": 0.0, **meta}
        ds = InputDataset(id=1, kind="sync_error", name="run", meta=meta, measurement=Measurement.from_arrays(channels))
        size = InputSize(id=1, kind="sync_error", n_samples=t.size, sample_rate=1e3, x_g=0.0, meta=meta,
                         ranges={n: (float(v.min()), float(v.max())) for n, v in channels.items()})
        trajectory, what, _ = kind._measured_trajectory(p, ds, tuning)
        assert what.startswith(said), what
        assert kind._measured_periods(p, size, tuning.n_steps) == pytest.approx(trajectory.n_steps, rel=0,
                                                                               abs=CONTROL_COUNTED_PERIODS_ABS)


def test_a_tuning_whose_comparison_runs_would_hold_too_much_is_refused_naming_the_dataset(client, db):
    """The cost at submission counts the runs that predict the measured sync_error runs too: each
    on its own reference at dt_s, taken from the rig when the request names no dataset."""
    rig = _rig(client)
    jobs = client.get("/api/v1/jobs").json()["total"]
    assert _submit(client, "controller_tune", rig["id"]).status_code == 202  # the defaults, no measured run yet
    short = upload_ok(client, _reference_csv(1.0), kind="sync_error", filename="short.csv", rig_id=str(rig["id"]),
                      meta=json.dumps({"X_g": 0.0}))
    accepted = _submit(client, "controller_tune", rig["id"])
    assert accepted.status_code == 202, accepted.text
    assert accepted.json()["dataset_ids"] == [short["id"]]
    # 2000 s at the default 0.1 ms: 2e7 periods of reference, 16 values each (3.21e8 with the tuning's), above 5e7;
    # the tuning itself holds 1.2e6
    long = upload_ok(client, _reference_csv(2000.0), kind="sync_error", filename="long.csv", rig_id=str(rig["id"]),
                     meta=json.dumps({"X_g": 0.0}))
    for named in ([], [long["id"]]):  # taken from the rig, or named
        r = _submit(client, "controller_tune", rig["id"], dataset_ids=named)
        assert r.status_code == 422, r.text
        assert {"dataset_ids", "params.dt_s"} <= {e["field"] for e in r.json()["errors"]}
        detail = r.json()["detail"]
        assert f"comparison runs on the {1 if named else 2} measured sync_error run(s)" in detail, detail
        assert f"(dataset {long['id']})" in detail and "DDFS_JOB_MAX_VALUES" in detail and "3.21e+08 values" in detail
    assert client.get("/api/v1/jobs").json()["total"] == jobs + 2  # the two accepted; nothing of the refused
    # the short one alone is accepted
    assert _submit(client, "controller_tune", rig["id"], dataset_ids=[short["id"]]).status_code == 202


def test_the_campaign_page_lists_the_rigs_tunings_with_gains_and_worst_cases(client, db):
    """A campaign is the rig's whole work: its page lists every succeeded tuning (newest first) with
    the tuned gains and their units and the worst-case max sync error default against tuned in µm,
    each linked to its job, and draws the latest one's views like the other comparisons."""
    from ddfs.pages.figures.numbers import significant

    rig = _rig(client)
    first = _run(client, db, "controller_tune", rig["id"], SMALL)
    second = _run(client, db, "controller_tune", rig["id"], {**SMALL, "controller": "pid", "tuned_gains": ["K_p"]})
    page = client.get(f"/rigs/{rig['id']}/campaign")
    assert page.status_code == 200
    html = page.text
    section = html[html.index('id="cmp-controller_tune"'):html.index('id="measured"')]
    table = section[section.index('data-view="table-tunings"'):section.index('class="views"')]
    assert "Max sync error, default (µm)" in table and "Max sync error, tuned (µm)" in table
    assert table.index(f'href="/jobs/{second["id"]}"') < table.index(f'href="/jobs/{first["id"]}"')  # newest first
    for job in (first, second):
        r = job["result"]
        for g in r["gains"]:
            shown = f"{g['name']} = {significant(g['value'])} {g['unit']}".rstrip()
            assert (shown in table) == g["tuned"], shown
        assert f"<td class=\"num\">{significant(1e6 * r['default_worst']['sync_max'])}</td>" in table
        assert f"<td class=\"num\">{significant(1e6 * r['tuned_worst']['sync_max'])}" in table
    assert "lambda = " in table and " 1/s" in table and "K_p = " in table
    # the latest one's views come with the page, as for the other kinds
    assert f'<div class="views" data-job="{second["id"]}">' in section and f'href="/jobs/{second["id"]}">job {second["id"]}</a>' in section
    embedded = json.loads(html.split('<script type="application/json" id="campaign-views">', 1)[1].split("</script>", 1)[0])
    assert embedded[str(second["id"])]["figures"][0]["id"] == "pareto_tracking_max"
    cmp = {c["kind"]: c for c in json.loads(html.split('id="campaign-data">', 1)[1].split("</script>", 1)[0])["comparisons"]}
    assert cmp["controller_tune"]["startable"] and cmp["controller_tune"]["dataset_ids"] == []
    report = client.get(f"/rigs/{rig['id']}/campaign/report.html")
    assert report.status_code == 200 and f"job {second['id']}" in report.text
