"""Round trips: generate on the virtual bench, upload through the API, run the identification
jobs as the engine runs them (``execute_job``), compare with the truth (issue 4 goals)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ddfs.ingest.writers import write_measurement
from ddfs.science.dynamics import modes
from ddfs.science.presets import paper_preset
from ddfs.science.friction_model import StribeckParameters
from ddfs.science.measurement import Measurement
from ddfs.science.virtual_bench import BenchRecord, accel_run, friction_points, hammer_test
from tests.api.helpers import run_job, upload_ok
from tests.tolerances import (ROUND_OFF_RTOL, VB_DAMPING_RTOL, VB_FREQUENCY_RTOL, VB_FRICTION_CS_RTOL, VB_FRICTION_VISCOUS_RTOL, VB_MASS_RTOL,
                              VB_STIFFNESS_RTOL)


def _upload(client, tmp_path, record: BenchRecord, fmt: str, rig_id: int) -> int:
    path = write_measurement(record.measurement, tmp_path / f"{record.name}.{fmt}")
    return upload_ok(client, path.read_bytes(), kind=record.kind, filename=path.name, rig_id=str(rig_id), name=record.name,
                     meta=json.dumps(record.meta))["id"]


@pytest.fixture
def paper_rig_id(client) -> int:
    r = client.post("/api/v1/rigs/presets/paper", json={})
    assert r.status_code == 201, r.text
    return r.json()["id"]


@pytest.mark.parametrize("hit", ["c1.y", "c1.z"])
def test_hammer_modes_within_issue4_goals(client, db, tmp_path, paper_rig_id, hit):
    rig = paper_preset()
    record = hammer_test(rig, np.random.default_rng(21), hit=hit, Z_g=0.15, X_g=0.2, double_hit=True)
    ds = _upload(client, tmp_path, record, "uff", paper_rig_id)
    result = run_job(client, db[1], "modal_extract", rig_id=paper_rig_id, dataset_ids=[ds], params={"f_min": 20.0, "f_max": 450.0, "frf": {"block_length_s": 1.0}})["result"]
    found = [(m["frequency_hz"], m["damping_ratio"]) for m in result["modes"]]
    # a y hit sees every elastic mode at Z_g > 0; a z hit sees the pitch-dominated ones
    expected = record.truth["modes"][1:] if hit == "c1.y" else record.truth["modes"][3:]
    for mode in expected:
        f, zeta = min(found, key=lambda p: abs(p[0] - mode["frequency_hz"]))
        assert abs(f - mode["frequency_hz"]) / mode["frequency_hz"] < VB_FREQUENCY_RTOL
        assert abs(zeta - mode["damping_ratio"]) / mode["damping_ratio"] < VB_DAMPING_RTOL


def test_friction_fit_within_issue4_goals(client, db, tmp_path, paper_rig_id):
    # Table 1's F_v (0.005 N s/m) is far below any noise; this truth has a viscous term the data can show
    truth = {"y1": StribeckParameters(F_C=30.0, F_S=60.0, v_s=5e-3, F_v=200.0),
             "y2": StribeckParameters(F_C=25.0, F_S=50.0, v_s=4e-3, F_v=150.0)}
    record = friction_points(paper_preset(), np.random.default_rng(22), friction=truth, noise_percent=1.0)
    ds = _upload(client, tmp_path, record, "csv", paper_rig_id)
    result = run_job(client, db[1], "friction_fit", rig_id=paper_rig_id, dataset_ids=[ds], params={})["result"]
    for ax, p in truth.items():
        got = result["axes"][ax]
        assert abs(got["F_C"] - p.F_C) / p.F_C < VB_FRICTION_CS_RTOL
        assert abs(got["F_S"] - p.F_S) / p.F_S < VB_FRICTION_CS_RTOL
        assert abs(got["F_v"] - p.F_v) / p.F_v < VB_FRICTION_VISCOUS_RTOL


def test_mass_identify_recovers_the_equivalent_masses(client, db, tmp_path, paper_rig_id):
    # the slide off centre in the test, the stored rig at X_g = 0: the job takes the test's X_g
    tested = paper_preset().with_changes(X_g=0.2)
    record = accel_run(tested, np.random.default_rng(23))
    ds = _upload(client, tmp_path, record, "csv", paper_rig_id)
    result = run_job(client, db[1], "mass_identify", rig_id=paper_rig_id, dataset_ids=[ds], params={})["result"]
    for name, m in record.truth["masses"].items():
        assert abs(result[name] - m) / m < VB_MASS_RTOL
        # eq. 21's error on ~650 kg, carried over to the nut mass
        assert abs(result["implied_nut_mass"][name] - getattr(tested, name)) < VB_MASS_RTOL * m
    assert result["X_g_source"] == "datasets" and result["X_g"] == pytest.approx(0.2, rel=ROUND_OFF_RTOL)


def test_model_update_returns_the_generating_stiffness(client, tmp_path, db):
    truth = paper_preset()
    start = truth.with_changes(k_e1=truth.k_e1 * 1.3, k_e2=truth.k_e2 * 0.8, k_bx=truth.k_bx * 1.2, k_bz=truth.k_bz * 0.7)
    r = client.post("/api/v1/rigs", json={"name": "mistuned paper rig", "parameters": start.to_dict()})
    assert r.status_code == 201, r.text
    rig_id = r.json()["id"]
    rows = {"mode": [], "frequency": [], "Z_g": [], "X_g": []}
    for z, x in ((0.0, 0.0), (0.15, 0.2), (0.3, 0.4)):
        for k, f in enumerate(modes(truth, Z_g=z, X_g=x).frequencies_hz[1:]):
            rows["mode"].append(k + 1.0)
            rows["frequency"].append(f)
            rows["Z_g"].append(z)
            rows["X_g"].append(x)
    table = BenchRecord(name="modal_table", kind="modal_table",
                        measurement=Measurement.from_arrays(rows, units={"frequency": "Hz", "Z_g": "m", "X_g": "m"}))
    ds = _upload(client, tmp_path, table, "csv", rig_id)
    result = run_job(client, db[1], "model_update", rig_id=rig_id, dataset_ids=[ds], params={"n_starts": 6})["result"]
    for name in ("k_e1", "k_e2", "k_bx", "k_bz"):
        assert abs(result["parameters"][name] - getattr(truth, name)) / getattr(truth, name) < VB_STIFFNESS_RTOL
