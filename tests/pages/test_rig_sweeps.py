"""The rig page's sweeps, built on the server: a group per X_g on the Z_g figure (per Z_g on the
X_g figure), both models equal to the dynamics core at the group's configuration, and every
measured mode (modal_table rows, modal_extract results) only in the group of its own X_g / Z_g."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ddfs.jobs.runner import execute_job
from ddfs.pages.figures.spec import drawn
from ddfs.science.dynamics import modes
from ddfs.science.rig import RigParameters
from tests.jobs.test_modal_compare import hammer_uff_files
from tests.tolerances import ROUND_OFF_RTOL, PAGES_DRAWN_RTOL

#: The table's configurations (m): two X_g at two heights.
TABLE = ((0.0, 0.0), (0.3, 0.0), (0.15, 0.2))
HAMMER = (0.15, 0.1)


def _modal_table(params: RigParameters) -> str:
    lines = ["mode,frequency,Z_g,X_g"]
    for z, x in TABLE:
        f = [v for v in modes(params, Z_g=z, X_g=x).frequencies_hz if v > 0]
        lines += [f"{k + 1},{1.02 * v:.6f},{z},{x}" for k, v in enumerate(f)]  # the bench 2 % above the model
    return "\n".join(lines) + "\n"


@pytest.fixture
def rig_with_modes(client, db, tmp_path):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    params = RigParameters.from_dict(rig["parameters"])
    r = client.post("/api/v1/datasets", data={"kind": "modal_table", "rig_id": str(rig["id"])},
                    files={"file": ("modes.csv", _modal_table(params).encode())})
    assert r.status_code == 201, r.text
    (path, meta), = [f for f in hammer_uff_files(params, [HAMMER], tmp_path, seed=3) if f[1]["hit"] == "c1.y"]
    r = client.post("/api/v1/datasets", data={"kind": "hammer", "rig_id": str(rig["id"]), "meta": json.dumps(meta)},
                    files={"file": (path.name, path.read_bytes())})
    assert r.status_code == 201, r.text
    job = client.post("/api/v1/jobs", json={"kind": "modal_extract", "rig_id": rig["id"], "dataset_ids": [r.json()["id"]],
                                            "params": {"f_min": 20.0, "f_max": 450.0, "frf": {"block_length_s": 1.0}}}).json()
    execute_job(db[1], job["id"], worker_id="test", heartbeat_s=None)
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "succeeded"
    return rig, params, job["id"]


def _groups(fig) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for t in fig["figure"]["data"]:
        out.setdefault(t["legendgroup"], []).append(t)
    return out


def test_sweeps_draw_each_measured_mode_in_the_group_of_its_own_configuration(client, rig_with_modes):
    rig, params, job_id = rig_with_modes
    views = client.get(f"/rigs/{rig['id']}/sweeps.json").json()
    figs = {f["id"]: f for f in views["figures"]}
    assert set(figs) == {"sweep_Z_g", "sweep_X_g"}
    for fig, ax in ((figs["sweep_Z_g"], "Z_g"), (figs["sweep_X_g"], "X_g")):
        layout = fig["figure"]["layout"]
        assert layout["xaxis"]["title"]["text"] == f"centre-of-gravity {ax} (mm)"
        assert layout["yaxis"]["title"]["text"] == "natural frequency (Hz)"

    zg = _groups(figs["sweep_Z_g"])
    # a group per measured X_g (0 is also the rig's own), nothing else
    assert set(zg) == {"X_g=0", "X_g=0.1", "X_g=0.2"}
    for group, traces in zg.items():
        x_g = float(group.split("=")[1])
        measured = [t for t in traces if t["name"].startswith("measured")]
        assert all(row[0] == pytest.approx(1e3 * x_g, rel=ROUND_OFF_RTOL) for t in measured for row in t["customdata"])
        names = {t["name"] for t in traces}
        assert f"5-DOF model, X_g = {1e3 * x_g:.0f} mm" + (" (the rig's)" if x_g == 0 else "") in names
        # the model lines are the dynamics core's modes at this X_g
        z_mm = 150.0
        model = [t for t in traces if t["name"].startswith("5-DOF")]
        k = model[0]["x"].index(z_mm) if z_mm in model[0]["x"] else int(np.argmin(np.abs(np.array(model[0]["x"]) - z_mm)))
        at = sorted(f for f in modes(params, Z_g=model[0]["x"][k] / 1e3, X_g=x_g).frequencies_hz if f > 0)
        assert sorted(t["y"][k] for t in model) == pytest.approx(at, rel=PAGES_DRAWN_RTOL, abs=0)
    # the table's rows at X_g = 0 (Z_g 0 and 300 mm), its row at X_g = 200 mm, the extracted modes at 100 mm
    (m0,) = [t for t in zg["X_g=0"] if t["name"].startswith("measured")]
    assert sorted(set(m0["x"])) == [0.0, 300.0] and all("dataset" in row[1] for row in m0["customdata"])
    (m100,) = [t for t in zg["X_g=0.1"] if t["name"].startswith("measured")]
    assert set(m100["x"]) == {150.0} and all(row[1] == f"job {job_id}" for row in m100["customdata"])
    (m200,) = [t for t in zg["X_g=0.2"] if t["name"].startswith("measured")]
    assert set(m200["x"]) == {150.0} and len(m200["y"]) == 4

    xg = _groups(figs["sweep_X_g"])
    assert set(xg) == {"Z_g=0", "Z_g=0.15", "Z_g=0.3"}
    (m150,) = [t for t in xg["Z_g=0.15"] if t["name"].startswith("measured")]
    assert set(m150["x"]) == {100.0, 200.0}  # the extracted modes and the table's row, at their X_g
    assert all(row[0] == pytest.approx(150.0, rel=ROUND_OFF_RTOL) for row in m150["customdata"])


def test_sweeps_of_a_rig_without_measurements_and_of_a_missing_rig(client):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    views = client.get(f"/rigs/{rig['id']}/sweeps.json").json()
    assert [len(_groups(f)) for f in views["figures"]] == [1, 1]
    assert any("No measured modes" in n for n in views["notes"])
    r = client.get("/rigs/999999/sweeps.json")
    assert r.status_code == 404 and "999999" in r.text


def test_drawn_numbers_are_the_nearest_doubles_to_five_significant_digits():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.standard_normal(2000) * 10.0 ** rng.integers(-12, 12, 2000), [0.0, 1.0, -1e-300, 123456.5, 9.99995]])
    assert drawn(values) == [float(f"{v:.5g}") for v in values]
    assert drawn([None, float("nan"), 2.5]) == [None, None, 2.5]
