"""Model answers of a stored rig: modes, sweeps, FRFs."""

import numpy as np
import pytest

from ddfs.jobs.kinds.modal_analysis import Table3Row
from ddfs.science.dynamics import frf, modes
from ddfs.science.presets import paper_preset
from tests.tolerances import DYN_FREQ_RTOL, DYN_RIGID_HZ_RTOL, PRESET_SHAPE_MAC_MIN, ROUND_OFF_RTOL, UPDATE_FREQ_RTOL


@pytest.fixture
def rig(client):
    return client.post("/api/v1/rigs/presets/paper").json()


def test_modes_match_the_science_core_and_carry_table3(client, rig):
    body = client.get(f"/api/v1/rigs/{rig['id']}/modes", params={"Z_g": 0.15}).json()
    direct = modes(paper_preset(), Z_g=0.15)
    assert [m["frequency_hz"] for m in body["modes"]] == pytest.approx(list(direct.frequencies_hz), rel=DYN_FREQ_RTOL)
    assert body["modes"][0]["frequency_hz"] == pytest.approx(0.0, abs=DYN_RIGID_HZ_RTOL * direct.frequencies_hz[-1])
    assert body["rig_revision"] == 1 and body["model"] == "paper"
    assert [r["frequency_hz"] for r in body["paper_table3"]] == [0.0, 48.4, 147.5, 317.2, 341.6]
    # The preset beside Table 3 and Table 4: its errors against the measurements are the paper's.
    rows = {r["row"]: r for r in body["table3"]}
    assert rows["w_2"]["model_hz"] == pytest.approx(48.4, rel=UPDATE_FREQ_RTOL) and rows["w_2"]["table4_measured_hz"] == 51.7
    # One shape with the modal_analysis result's table3: errors are fractions (the views show %).
    assert rows["w_2"]["model_error_vs_measured"] == pytest.approx(abs(rows["w_2"]["model_hz"] - 51.7) / 51.7, rel=ROUND_OFF_RTOL)
    assert rows["w_2"] == Table3Row.model_validate(rows["w_2"]).model_dump(mode="json")
    assert set(body["modes"][1]["shape"]) == {"y1", "y2", "y", "theta_gz", "theta_gx"}
    # shapes beside the frequencies: Table 3's printed vector, the model's, and their MAC
    assert rows["w_2"]["paper_vector"] == [1, -1, 0, -0.55, 0]
    assert rows["w_4"]["mac"] >= PRESET_SHAPE_MAC_MIN and rows["w_4"]["shape_clear"] is True
    assert len(rows["w_4"]["model_shape_scaled"]) == 5 and rows["w_3"]["frequency_error"] < 0.01


def test_modes_follow_the_revision(client, rig):
    client.patch(f"/api/v1/rigs/{rig['id']}", json={"parameters": {"k_bz": rig["parameters"]["k_bz"] * 4}})
    new = client.get(f"/api/v1/rigs/{rig['id']}/modes").json()
    old = client.get(f"/api/v1/rigs/{rig['id']}/modes", params={"revision": 1}).json()
    assert new["rig_revision"] == 2 and old["rig_revision"] == 1
    assert max(m["frequency_hz"] for m in new["modes"]) > max(m["frequency_hz"] for m in old["modes"])


def test_two_dof_model(client, rig):
    body = client.get(f"/api/v1/rigs/{rig['id']}/modes", params={"model": "two_dof"}).json()
    assert body["model"] == "two_dof" and len(body["modes"]) == 2


def test_sweep_over_z_g_and_a_grid(client, rig):
    line = client.get(f"/api/v1/rigs/{rig['id']}/modes/sweep", params={"param": "Z_g", "start": 0, "stop": 0.3, "num": 7}).json()
    assert line["values"]["Z_g"] == pytest.approx(list(np.linspace(0, 0.3, 7)), rel=ROUND_OFF_RTOL)
    assert len(line["modes"]) == 5 and all(len(m["frequency_hz"]) == 7 for m in line["modes"])
    grid = client.get(f"/api/v1/rigs/{rig['id']}/modes/sweep",
                      params={"param": "Z_g", "start": 0, "stop": 0.3, "num": 4, "param2": "X_g", "start2": 0, "stop2": 0.2, "num2": 3}).json()
    assert np.array(grid["modes"][2]["frequency_hz"]).shape == (4, 3)


@pytest.mark.parametrize("params, needle", [
    ({"param": "Z_g", "start": 0, "stop": 0.3, "num": 1000, "param2": "X_g", "start2": 0, "stop2": 0.1, "num2": 1000}, "points"),
    ({"param": "X_g", "start": 0, "stop": 5.0, "num": 3}, "X_g"),
    ({"param": "Z_g", "start": 0, "stop": 0.3, "model": "nine_dof"}, "model"),
])
def test_bad_sweeps_are_422(client, rig, params, needle):
    r = client.get(f"/api/v1/rigs/{rig['id']}/modes/sweep", params=params)
    assert r.status_code == 422 and needle in r.json()["detail"]


def test_frf_matches_the_science_core(client, rig):
    body = client.get(f"/api/v1/rigs/{rig['id']}/frf", params={"input": "y1", "output": "y2", "f_min": 10, "f_max": 400, "num": 50}).json()
    h = frf(paper_preset(), input="y1", output="y2", frequency_hz=np.linspace(10, 400, 50))
    np.testing.assert_allclose(np.array(body["re"]) + 1j * np.array(body["im"]), h, rtol=ROUND_OFF_RTOL)
    assert body["unit"] == "m/N"
    bad = client.get(f"/api/v1/rigs/{rig['id']}/frf", params={"output": "nowhere"})
    assert bad.status_code == 422
    assert client.get("/api/v1/rigs/999/modes").status_code == 404
