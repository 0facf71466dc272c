"""The identification job kinds end to end inside one database: upload through the API,
submit through the API, run with the real runner, read the result through the API."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

from ddfs.jobs.runner import execute_job
from ddfs.science.dynamics import modes
from ddfs.science.presets import paper_preset
from ddfs.science.friction_model import StribeckParameters, friction_force
from tests.api.helpers import accel_cycles, csv_bytes, run_job, upload_ok
from tests.real_data import real_file, real_files
from tests.science.identification.identification_cases import early_impact_record
from tests.tolerances import (FRICTION_EXACT_RTOL, IDENT_FREQUENCY_RTOL, FRICTION_REAL_COULOMB_LINE_RTOL, JOB_FIT_RESIDUAL, JOB_FRF_RTOL,
                              JOB_FRICTION_RTOL, JOB_MASS_RTOL, JOB_MODAL_FREQ_RTOL, JOB_UPDATE_RTOL,
                              MASS_IDENTITY_RTOL, PRINTED_1DP_ABS, ROUND_OFF_RTOL)


def test_frf_estimate_recovers_a_known_filter_and_stores_an_frf_dataset(client, db):
    rng = np.random.default_rng(3)
    fs, n = 1000.0, 60_000
    u = rng.normal(size=n)
    b, a = signal.butter(2, [40, 120], btype="band", fs=fs)
    y = signal.lfilter(b, a, u)
    sweep = upload_ok(client, csv_bytes({"time": np.arange(n) / fs, "u": u, "y": y}), kind="sweep_sine",
                    meta=json.dumps({"inputs": ["u"], "outputs": ["y"], "Z_g": 0.15}))
    job = run_job(client, db[1], "frf_estimate", dataset_ids=[sweep["id"]], params={"segment_s": 1.0})
    assert job["result"]["n_averages"] > 50 and job["output_dataset_ids"]
    frf = client.get(f"/api/v1/datasets/{job['output_dataset_ids'][0]}").json()
    assert frf["kind"] == "frf" and frf["source_ids"] == [sweep["id"]] and frf["source_job_id"] == job["id"]
    assert frf["meta"]["Z_g"] == 0.15
    data = client.get(f"/api/v1/datasets/{frf['id']}/data", params={"max_points": 100000}).json()["channels"]
    f = np.array(data["frequency"])
    h = np.array(data["y__u_re"]) + 1j * np.array(data["y__u_im"])
    _, truth = signal.freqz(b, a, worN=f, fs=fs)
    band = (f > 20) & (f < 300)
    np.testing.assert_allclose(h[band], truth[band], rtol=JOB_FRF_RTOL, atol=JOB_FRF_RTOL * np.abs(truth[band]).max())
    # The derived dataset feeds the next analysis.
    assert client.delete(f"/api/v1/datasets/{sweep['id']}").status_code == 409  # its FRF depends on it


def _beam_frf_files():
    return real_files("beam-frf", "meas_point_*.txt")


def test_modal_extract_on_the_real_beam_frfs(client, db):
    ids = []
    for path in _beam_frf_files():
        meta = {"frequency_step": 1.0, "frequency_start": 0.0, "channel": path.stem, "quantity": "accelerance"}
        ids.append(upload_ok(client, path.read_bytes(), kind="frf", filename=path.name, meta=json.dumps(meta))["id"])
    job = run_job(client, db[1], "modal_extract", dataset_ids=ids, params={"f_min": 20, "f_max": 1000, "max_order": 60})
    found = np.array([m["frequency_hz"] for m in job["result"]["modes"]])
    for expected in (52, 142, 279, 460, 687, 959):
        assert np.min(np.abs(found - expected)) / expected < JOB_MODAL_FREQ_RTOL, (expected, found)
    assert job["result"]["stabilisation"]["orders"] and job["result"]["stabilisation"]["selected"]
    fit = job["result"]["frf_fit"]  # the modal model drawn over the measured FRF on the job page
    measured = np.array(fit["measured_re"]) + 1j * np.array(fit["measured_im"])
    fitted = np.array(fit["fitted_re"]) + 1j * np.array(fit["fitted_im"])
    assert len(fit["frequency_hz"]) == measured.size == fitted.size
    assert np.linalg.norm(fitted - measured) < JOB_FIT_RESIDUAL * np.linalg.norm(measured)


def test_friction_fit_on_steady_state_points(client, db):
    rng = np.random.default_rng(1)
    truth = {"y1": StribeckParameters(F_C=30.2, F_S=117.7, v_s=1.22e-3, F_v=120.0), "y2": StribeckParameters(F_C=26.9, F_S=102.1, v_s=1.82e-3, F_v=90.0)}
    speeds = np.geomspace(2e-4, 0.25, 40)
    v = np.concatenate([speeds, -speeds])
    cols = {"axis": [], "velocity": [], "force": []}
    for code, (name, p) in enumerate(truth.items(), start=1):
        f = friction_force(v, p)
        cols["axis"].append(np.full(v.size, code)), cols["velocity"].append(v), cols["force"].append(f * (1 + 0.01 * rng.normal(size=v.size)))
    ds = upload_ok(client, csv_bytes({k: np.concatenate(c) for k, c in cols.items()}), kind="friction")
    # The noise above is proportional to the force: say so, and the points are weighted by 1/|F|.
    job = run_job(client, db[1], "friction_fit", dataset_ids=[ds["id"]], params={"noise": "proportional"})
    for name, p in truth.items():
        fit = job["result"]["axes"][name]
        assert fit["F_C"] == pytest.approx(p.F_C, rel=JOB_FRICTION_RTOL)
        assert fit["F_S"] == pytest.approx(p.F_S, rel=JOB_FRICTION_RTOL)
        assert fit["F_v"] == pytest.approx(p.F_v, rel=2 * JOB_FRICTION_RTOL)
        assert fit["stderr"]["F_C"] > 0


def test_friction_figures_draw_both_sides_of_an_asymmetric_fit_over_the_points_it_used(client, db):
    # Friction logged with the opposite sign (invert_force), different on each side.
    positive, negative = StribeckParameters(F_C=30.0, F_S=110.0, v_s=1.5e-3, F_v=100.0), StribeckParameters(F_C=22.0, F_S=80.0, v_s=1.5e-3, F_v=100.0)
    speeds = np.geomspace(2e-4, 0.2, 30)
    v = np.concatenate([speeds, -speeds])
    f = np.concatenate([friction_force(speeds, positive), friction_force(-speeds, negative)])
    ds = upload_ok(client, csv_bytes({"axis": np.ones(v.size), "velocity": v, "force": -f}), kind="friction")
    job = run_job(client, db[1], "friction_fit", dataset_ids=[ds["id"]], params={"asymmetric": True, "invert_force": True})
    fit = job["result"]["axes"]["y1"]
    assert fit["F_C"] == pytest.approx(positive.F_C, rel=JOB_FRICTION_RTOL)
    assert fit["negative"]["F_C"] == pytest.approx(negative.F_C, rel=JOB_FRICTION_RTOL)
    views = client.get(f"/api/v1/jobs/{job['id']}/figures").json()
    traces = {t["name"]: t for t in views["figures"][0]["figure"]["data"]}
    # The points drawn are the result's (force sign as fitted), not the raw dataset.
    assert traces["points fitted, y1"]["y"] == job["result"]["points"]["force"]
    assert min(traces["points fitted, y1"]["y"]) < 0 < max(traces["points fitted, y1"]["y"])
    pos, neg = traces["fitted eq. 20, y1 positive"], traces["fitted eq. 20, y1 negative"]
    assert min(pos["x"]) > 0 and max(neg["x"]) < 0
    # Each side is eq. 20 with its own parameters: the curves differ by the fitted F_C at speed.
    assert neg["y"][0] == pytest.approx(-friction_force(np.array([-neg["x"][0]]), negative)[0], rel=JOB_FRICTION_RTOL)
    assert views["figures"][0]["figure"]["layout"]["xaxis"]["title"]["text"] == "velocity (m/s)"
    rows = {(r["axis"], r["parameter"]): r for r in views["tables"][0]["rows"]}
    # cells rounded on the server keep the exact value beside the text (the CSV takes the value)
    assert rows[("y1 negative", "F_C")]["value"]["value"] == fit["negative"]["F_C"] and rows[("y1 positive", "F_v")]["unit"] == "N s/m"
    assert rows[("y1 negative", "F_C")]["value"]["text"].startswith("22.0000 ± ")


def test_friction_fit_on_the_real_test_file(client, db):
    content = real_file("friction/test_data_1.csv").read_bytes()
    ds = upload_ok(client, content, kind="friction", filename="test_data_1.csv",
                 meta=json.dumps({"axis": "y1", "columns": {"Time": "time", "Velocity": "velocity", "Friction": "force"}}))
    job = run_job(client, db[1], "friction_fit", dataset_ids=[ds["id"]], params={"raw_runs": "auto"})
    assert "every sample" in " ".join(job["result"]["notes"])
    fit = job["result"]["axes"]["y1"]
    p = StribeckParameters(**{k: fit[k] for k in ("F_C", "F_S", "v_s", "delta", "F_v")})
    data = np.loadtxt(real_file("friction/test_data_1.csv"), delimiter=",", skiprows=1)
    v, force = data[:, 1], data[:, 3]
    # The fit used every sample moving with the force along the motion (eq. 20 holds there);
    # its rmse is theirs, computed here from the fitted parameters
    used = (v != 0) & (np.sign(v) == np.sign(force))
    assert fit["n_points"] == used.sum() == 415
    residual = np.abs(force[used]) - friction_force(np.abs(v[used]), p)
    assert fit["rmse"] == pytest.approx(np.sqrt(np.mean(residual**2)), rel=FRICTION_EXACT_RTOL)
    # Above 0.8 m/s the fitted Stribeck term is gone (< 1e-3 of F_C) and the file is a straight
    # line, F_C + F_v |v|: eq. 20 fitted to all samples lies on the line a plain least squares
    # draws through those alone
    fast = np.abs(v) > 0.8
    assert (p.F_S - p.F_C) * np.exp(-((0.8 / p.v_s) ** p.delta)) < 1e-3 * p.F_C
    line = np.polyval(np.polyfit(np.abs(v[fast]), np.abs(force[fast]), 1), np.abs(v[fast]))
    np.testing.assert_allclose(friction_force(np.abs(v[fast]), p), line, rtol=FRICTION_REAL_COULOMB_LINE_RTOL)


def test_mass_identify_with_rig_friction(client, db):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    fr = {"F_C": 30.2, "F_S": 117.7, "v_s": 1.22e-3, "F_v": 0.0052, "delta": 2.0}
    client.patch(f"/api/v1/rigs/{rig['id']}", json={"parameters": {"friction": {"y1": fr, "y2": fr}}})
    rng = np.random.default_rng(5)
    t, a, v = accel_cycles()  # +-2 m/s^2 phases, 0.5 s each, cruise between
    rows = []
    # eq. 21 sees the reflected rotor, the nut and the stage share at the test's X_g = 0.1 m
    preset = paper_preset()
    tested = preset.drive_masses(0.1)
    for code, m in ((1, tested["y1"]), (2, tested["y2"])):
        p = StribeckParameters(**fr)
        force = m * a + friction_force(v, p)
        rows.append(np.column_stack([t, np.full(t.size, code), a + rng.normal(0, 0.02, t.size), v, force + rng.normal(0, 0.1, t.size)]))
    data = np.vstack(rows)
    content = csv_bytes({"time": data[:, 0], "axis": data[:, 1], "acceleration": data[:, 2], "velocity": data[:, 3], "force": data[:, 4]})
    # Two axes share time stamps: store one dataset per axis.
    ids = []
    for code in (1, 2):
        d = data[data[:, 1] == code]
        ids.append(upload_ok(client, csv_bytes({"time": d[:, 0], "axis": d[:, 1], "acceleration": d[:, 2], "velocity": d[:, 3], "force": d[:, 4]}),
                             kind="accel_run", meta=json.dumps({"X_g": 0.1}))["id"])
    del content
    job = run_job(client, db[1], "mass_identify", dataset_ids=ids, rig_id=rig["id"])
    result = job["result"]
    assert result["m_y1"] == pytest.approx(tested["y1"], rel=JOB_MASS_RTOL)
    assert result["m_y2"] == pytest.approx(tested["y2"], rel=JOB_MASS_RTOL)
    assert result["X_g"] == 0.1 and result["X_g_source"] == "datasets"
    assert result["reflected_drive_mass"]["m_y1"] == pytest.approx(263.7, abs=PRINTED_1DP_ABS)
    for name, nut in (("m_y1", 7.53), ("m_y2", 7.61)):  # Table 1's nut masses
        # m_eq = m_r + m_y + share at the datasets' X_g (eq. 14, 21): the nut's error is m_eq's, kg for kg
        axis = "y" + name[-1]
        assert result["implied_nut_mass"][name] - nut == pytest.approx(result[name] - tested[axis], abs=MASS_IDENTITY_RTOL * tested[axis])
    # datasets at two centre-of-gravity settings cannot share one stage share
    other = upload_ok(client, csv_bytes({"time": d[:, 0], "axis": d[:, 1], "acceleration": d[:, 2], "velocity": d[:, 3], "force": d[:, 4]}),
                      kind="accel_run", filename="other.csv", meta=json.dumps({"X_g": -0.1}))["id"]
    r = client.post("/api/v1/jobs", json={"kind": "mass_identify", "dataset_ids": [ids[0], other], "rig_id": rig["id"], "params": {}})
    execute_job(db[1], r.json()["id"], worker_id="test", heartbeat_s=None)
    failed = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert failed["status"] == "failed" and "different X_g" in failed["error"]


def test_model_update_from_a_modal_table_and_apply(client, db):
    truth = paper_preset()
    rig = client.post("/api/v1/rigs", json={"name": "detuned", "parameters": {
        **truth.to_dict(), "k_e1": truth.k_e1 * 1.5, "k_e2": truth.k_e2 * 0.7, "k_bx": truth.k_bx * 1.3, "k_bz": truth.k_bz * 0.8}}).json()
    rows = []
    # The preset's screws are equal: at X_g = 0 alone the frequencies depend on k_e1 - k_e2 only
    # to second order (1 % frequency error -> ~1500 % in k_e1, k_e2); X_g = L/4 breaks the symmetry.
    for z in (0.0, 0.15, 0.3):
        for x in (0.0, truth.L / 4):
            for mode in modes(truth, Z_g=z, X_g=x).modes[1:]:
                rows.append((mode.index, mode.frequency_hz, z, x))
    rows = np.array(rows)
    table = upload_ok(client, csv_bytes({"mode": rows[:, 0], "frequency": rows[:, 1], "Z_g": rows[:, 2], "X_g": rows[:, 3]}), kind="modal_table")
    job = run_job(client, db[1], "model_update", dataset_ids=[table["id"]], rig_id=rig["id"], params={"n_starts": 12})
    fitted = job["result"]["parameters"]
    for name in ("k_e1", "k_e2", "k_bx", "k_bz"):
        assert fitted[name] == pytest.approx(getattr(truth, name), rel=JOB_UPDATE_RTOL), name
    assert job["result"]["unidentifiable"] == [] and job["result"]["weakly_determined"] == []
    applied = client.post(f"/api/v1/jobs/{job['id']}/apply").json()
    assert applied["revision"] == 2
    assert client.get(f"/api/v1/rigs/{rig['id']}").json()["parameters"]["k_e1"] == pytest.approx(fitted["k_e1"], rel=ROUND_OFF_RTOL)
    # Applying the same result again changes nothing: the same revision, no new one.
    again = client.post(f"/api/v1/jobs/{job['id']}/apply")
    assert again.status_code == 200 and again.json()["revision"] == 2
    assert len(client.get(f"/api/v1/rigs/{rig['id']}/revisions").json()) == 2


def test_modal_extract_on_picked_poles_is_a_new_job_with_lineage(client, db):
    """Issue 12: the automatic selection's diagram, then LSFD on exactly the poles picked on it."""
    ids = []
    for path in _beam_frf_files():
        meta = {"frequency_step": 1.0, "frequency_start": 0.0, "channel": path.stem, "quantity": "accelerance"}
        ids.append(upload_ok(client, path.read_bytes(), kind="frf", filename=path.name, meta=json.dumps(meta))["id"])
    auto = run_job(client, db[1], "modal_extract", dataset_ids=ids, params={"f_min": 20, "f_max": 1000})
    result = auto["result"]
    assert result["max_order"] >= 48 and result["stabilisation"]["selection"] == "automatic"
    assert isinstance(result["warnings"], list) and len(result["auto_mac"]) == len(result["modes"])
    assert all({"mpd_deg", "frequency_std_hz", "damping_std", "n_stable_orders"} <= set(m) for m in result["modes"])
    picks = [{"frequency_hz": c["frequency_hz"], "damping_ratio": c["damping_ratio"]}
             for c in result["stabilisation"]["columns"] if c["selected"]][:3]
    picked = run_job(client, db[1], "modal_extract", dataset_ids=ids,
                  params={"f_min": 20, "f_max": 1000, "poles": picks, "from_job_id": auto["id"]})
    assert picked["params"]["from_job_id"] == auto["id"] and picked["result"]["from_job_id"] == auto["id"]
    assert picked["result"]["stabilisation"]["selection"] == "picked"
    np.testing.assert_allclose([m["frequency_hz"] for m in picked["result"]["modes"]], [p["frequency_hz"] for p in picks], rtol=ROUND_OFF_RTOL)
    r = client.post("/api/v1/jobs", json={"kind": "modal_extract", "dataset_ids": ids,
                                          "params": {"f_min": 20, "f_max": 1000, "poles": [{"frequency_hz": 50, "damping_ratio": 1.5}]}})
    assert r.status_code == 422 and r.headers["content-type"].startswith("application/problem+json")


def test_modal_extract_reports_complex_modes_when_min_mpc_is_lowered(client, db):
    """The shape test's threshold through the API: the twin-drive gantry with a damper on one side
    (identification_cases.local_damper_frfs, its true pair of modes MPC 0.32 and 0.34; the science
    test test_mode_selection::test_complex_modes_of_a_local_damper_... has the figures). With the
    default min_mpc (0.5) the job reports the 349.6 Hz mode alone and lists the 518 Hz resonance as a
    candidate whose reason names min_mpc; with min_mpc = 0.3 it reports it (517.9 Hz, MPC 0.74)."""
    from ddfs.science.identification.mode_confirmation import MIN_MPC
    from tests.science.identification.identification_cases import local_damper_frfs
    from tests.science.identification.test_mode_selection import COMPLEX_MODES_MIN_MPC

    case = local_damper_frfs(np.random.default_rng(12))
    columns = {"frequency": case.frequency_hz}
    for k, h in enumerate(case.H):
        columns[f"acc_{k + 1}__hammer_re"], columns[f"acc_{k + 1}__hammer_im"] = h.real, h.imag
    ds = upload_ok(client, csv_bytes(columns), kind="frf", filename="local_damper_frf.csv", meta=json.dumps({"quantity": "accelerance"}))
    band = {"f_min": case.f_min, "f_max": case.f_max}
    default = run_job(client, db[1], "modal_extract", dataset_ids=[ds["id"]], params=band)
    lowered = run_job(client, db[1], "modal_extract", dataset_ids=[ds["id"]], params={**band, "min_mpc": COMPLEX_MODES_MIN_MPC})
    assert default["params"]["min_mpc"] == MIN_MPC and lowered["params"]["min_mpc"] == COMPLEX_MODES_MIN_MPC
    beam_hz, pair_hz = case.truth.natural_frequencies_hz[0], case.truth.natural_frequencies_hz[1:]
    np.testing.assert_allclose([m["frequency_hz"] for m in default["result"]["modes"]], [beam_hz], rtol=IDENT_FREQUENCY_RTOL)
    at_pair = [c for c in default["result"]["candidates"] if abs(c["frequency_hz"] - pair_hz.mean()) < 2 * np.ptp(pair_hz)]
    assert at_pair and all(f"below min_mpc = {MIN_MPC:g}" in " ".join(c["reasons"]) for c in at_pair), default["result"]["candidates"]
    modes = lowered["result"]["modes"]
    assert len(modes) == 2, [m["frequency_hz"] for m in modes]
    np.testing.assert_allclose(modes[1]["frequency_hz"], pair_hz, rtol=IDENT_FREQUENCY_RTOL)
    assert modes[1]["verdict"] == "accepted" and modes[1]["mpc"] > COMPLEX_MODES_MIN_MPC


def test_frf_estimate_takes_an_impact_at_the_first_samples_with_the_defaults(client, db):
    rec = early_impact_record(np.random.default_rng(2), sample_rate_hz=20_000.0, hit_sample=5).record
    m = rec.to_measurement()
    ds = upload_ok(client, csv_bytes({name: m[name] for name in m.names}, [f"{n} [{m.channel(n).unit}]" if m.channel(n).unit else n for n in m.names]),
                   kind="hammer", meta=json.dumps({"outputs": list(rec.response_names)}))
    job = run_job(client, db[1], "frf_estimate", dataset_ids=[ds["id"]])
    hit = job["result"]["hits"][0]
    assert job["result"]["n_accepted"] == 1 and hit["accepted"] and hit["pre_trigger_s"] < 5e-4
    assert "offset_source" in hit and hit["force_offset_n"] == 0.0
