"""Rig endpoints: create, validate, revise, list, delete."""

import pytest

from ddfs.science.presets import paper_preset
from tests.tolerances import ROUND_OFF_RTOL


@pytest.fixture
def rig_parameters():
    return paper_preset().to_dict()


def test_create_get_list(client, rig_parameters):
    r = client.post("/api/v1/rigs", json={"name": "bench A", "parameters": rig_parameters})
    assert r.status_code == 201, r.text
    rig = r.json()
    assert rig["revision"] == 1 and rig["parameters"]["m_s"] == pytest.approx(rig_parameters["m_s"], rel=ROUND_OFF_RTOL)
    assert client.get(f"/api/v1/rigs/{rig['id']}").json()["name"] == "bench A"
    page = client.get("/api/v1/rigs").json()
    assert page["total"] == 1 and page["items"][0]["id"] == rig["id"]


def test_invalid_parameters_are_named(client, rig_parameters):
    bad = dict(rig_parameters, m_s=-5.0)
    bad.pop("k_e1")
    r = client.post("/api/v1/rigs", json={"name": "bad", "parameters": bad})
    assert r.status_code == 422
    fields = {e["field"] for e in r.json()["errors"]}
    assert {"m_s", "k_e1"} <= fields
    assert client.get("/api/v1/rigs").json()["total"] == 0


def test_x_g_beyond_half_span_is_refused(client, rig_parameters):
    bad = dict(rig_parameters, X_g=rig_parameters["L"])
    r = client.post("/api/v1/rigs", json={"name": "bad", "parameters": bad})
    assert r.status_code == 422 and "X_g" in r.json()["detail"]


def test_duplicate_name_conflicts(client, rig_parameters):
    assert client.post("/api/v1/rigs", json={"name": "dup", "parameters": rig_parameters}).status_code == 201
    r = client.post("/api/v1/rigs", json={"name": "dup", "parameters": rig_parameters})
    assert r.status_code == 409


def test_patch_makes_a_new_revision_and_keeps_the_old(client, rig_parameters):
    rig = client.post("/api/v1/rigs", json={"name": "rev", "parameters": rig_parameters}).json()
    r = client.patch(f"/api/v1/rigs/{rig['id']}", json={"parameters": {"Z_g": 0.15}, "note": "workpiece clamped"})
    assert r.status_code == 200, r.text
    assert r.json()["revision"] == 2 and r.json()["parameters"]["Z_g"] == pytest.approx(0.15, rel=ROUND_OFF_RTOL)
    revs = client.get(f"/api/v1/rigs/{rig['id']}/revisions").json()
    assert [v["revision"] for v in revs] == [2, 1]
    assert revs[1]["parameters"]["Z_g"] == pytest.approx(rig_parameters.get("Z_g", 0.0), rel=ROUND_OFF_RTOL)
    assert revs[0]["note"] == "workpiece clamped"
    # An unchanged value makes no new revision.
    same = client.patch(f"/api/v1/rigs/{rig['id']}", json={"parameters": {"Z_g": 0.15}}).json()
    assert same["revision"] == 2


def test_patch_with_invalid_value_changes_nothing(client, rig_parameters):
    rig = client.post("/api/v1/rigs", json={"name": "p", "parameters": rig_parameters}).json()
    r = client.patch(f"/api/v1/rigs/{rig['id']}", json={"parameters": {"k_bx": 0}})
    assert r.status_code == 422 and "k_bx" in r.json()["detail"]
    assert client.get(f"/api/v1/rigs/{rig['id']}").json()["revision"] == 1


def test_delete_and_404(client, rig_parameters):
    rig = client.post("/api/v1/rigs", json={"name": "gone", "parameters": rig_parameters}).json()
    assert client.delete(f"/api/v1/rigs/{rig['id']}").status_code == 204
    r = client.get(f"/api/v1/rigs/{rig['id']}")
    assert r.status_code == 404 and r.headers["content-type"].startswith("application/problem+json")


def test_rig_with_datasets_cannot_be_deleted(client, rig_parameters):
    rig = client.post("/api/v1/rigs", json={"name": "busy", "parameters": rig_parameters}).json()
    csv = b"axis,velocity,force\ny1,0.01,40\ny1,0.02,41\ny2,0.01,38\n"
    up = client.post("/api/v1/datasets", data={"kind": "friction", "rig_id": str(rig["id"])}, files={"file": ("f.csv", csv, "text/csv")})
    assert up.status_code == 201, up.text
    r = client.delete(f"/api/v1/rigs/{rig['id']}")
    assert r.status_code == 409 and "dataset" in r.json()["detail"]


def test_paper_preset_endpoint(client):
    r = client.post("/api/v1/rigs/presets/paper")
    assert r.status_code == 201, r.text
    assert r.json()["parameters"]["m_s"] == pytest.approx(510.0, rel=ROUND_OFF_RTOL)
    assert client.post("/api/v1/rigs/presets/paper").status_code == 201  # a second copy gets its own name
    params = r.json()["parameters"]
    assert params["drive_inertia"] == "rotor_and_lead" and params["m_r1"] is None


def test_old_reading_preset_endpoint_and_unknown_preset(client):
    r = client.post("/api/v1/rigs/presets/paper_nut_mass")
    assert r.status_code == 201, r.text
    assert r.json()["parameters"]["drive_inertia"] == "nut_only" and r.json()["parameters"]["J_gz"] == 78.0
    r = client.post("/api/v1/rigs/presets/flywheel")
    assert r.status_code == 404 and "paper_nut_mass" in r.json()["detail"]
    assert r.headers["content-type"].startswith("application/problem+json")


def test_a_rig_stored_before_drive_inertia_existed_loads_with_the_old_reading(client):
    old = paper_preset().to_dict()
    for key in ("drive_inertia", "m_r1", "m_r2"):
        old.pop(key)
    r = client.post("/api/v1/rigs", json={"name": "stored before issue 15", "parameters": old})
    assert r.status_code == 201, r.text
    assert r.json()["parameters"]["drive_inertia"] == "nut_only"
    bad = dict(old, drive_inertia="reflected_mass")
    r = client.post("/api/v1/rigs", json={"name": "missing m_r", "parameters": bad})
    assert r.status_code == 422 and {e["field"] for e in r.json()["errors"]} >= {"m_r1", "m_r2"}


def test_parameter_schema_has_units(client):
    schema = client.get("/api/v1/rigs/parameters").json()
    by_name = {p["name"]: p for p in schema}
    assert by_name["m_s"]["unit"] == "kg" and by_name["k_e1"]["unit"] == "N/m"
