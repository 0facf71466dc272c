"""Uploads through the browser: the kind proposed from the file and confirmed by the user,
configuration fields that apply to one drop only, metadata edited in the preview and on the
dataset page (through PATCH), Latin-1 UFF headers shown as written."""

from __future__ import annotations

import httpx
import numpy as np
import pytest

from tests.real_data import real_file

pytestmark = pytest.mark.browser

WAIT_MS = 20_000
http = httpx.Client(timeout=60)  # the two cores are shared: calls can take seconds


def _drop(page, name: str, content: bytes, mime: str = "text/csv") -> None:
    page.set_input_files("#upload-input", files=[{"name": name, "mimeType": mime, "buffer": content}])


def _sync_csv(n: int = 200) -> bytes:
    t = np.arange(n) / 1000.0
    ref = 0.01 * t
    rows = "\n".join(f"{a:.4f},{r:.6e},{r + 1e-6:.6e},{r:.6e},{r - 2e-6:.6e}" for a, r in zip(t, ref))
    return f"time,y1_ref,y1,y2_ref,y2\n{rows}\n".encode()


def test_a_uff_frf_dropped_as_it_is_is_proposed_as_frf_and_shows_its_latin1_unit(page, server):
    page.goto("/datasets")
    assert page.input_value("#upload-kind") == ""  # propose from each file
    _drop(page, "non_ascii_header.uff", real_file("uff/non_ascii_header.uff").read_bytes(), "application/octet-stream")
    item = page.locator('.upload-item[data-file="non_ascii_header.uff"]')
    item.locator(".confirm-kind").wait_for(timeout=WAIT_MS)
    assert item.get_attribute("data-state") == "confirm"  # nothing is sent before the user confirms
    assert item.locator(".confirm-kind").input_value() == "frf"
    assert "function type 4 (frequency response function)" in item.locator(".proposal").inner_text()
    item.get_by_role("button", name="Upload").click()
    item.locator(".preview table").first.wait_for(timeout=WAIT_MS)
    assert "(1/N)*(m/s²)" in item.locator(".preview").inner_text()


@pytest.mark.parametrize("name, content, kind, why", [
    ("points.csv", b"axis,velocity [m/s],force [N]\ny1,0.01,40\ny1,-0.01,-40\n", "friction", "axis, velocity, force"),
    ("raw-run.csv", b"time,axis,position,force\n0,1,0,30\n0.001,1,0.00001,31\n", "friction", "position"),
    ("sync.csv", _sync_csv(), "sync_error", "y1_ref"),
    ("hit.csv", b"time,force,acc\n0,0,0\n0.001,5,1\n", "hammer", "force"),
])
def test_the_kind_is_proposed_from_the_columns(page, server, name, content, kind, why):
    page.goto("/datasets")
    _drop(page, name, content)
    item = page.locator(f'.upload-item[data-file="{name}"]')
    item.locator(".confirm-kind").wait_for(timeout=WAIT_MS)
    assert item.locator(".confirm-kind").input_value() == kind
    assert why in item.locator(".proposal").inner_text()


def test_the_user_can_override_the_proposal_or_remove_the_file(page, server):
    page.goto("/datasets")
    _drop(page, "chirp-run.csv", b"time,force,acc\n0,0,0\n0.001,5,1\n0.002,3,2\n")
    item = page.locator('.upload-item[data-file="chirp-run.csv"]')
    item.locator(".confirm-kind").wait_for(timeout=WAIT_MS)
    assert item.locator(".confirm-kind").input_value() == "sweep_sine"  # the name says chirp
    item.locator(".confirm-kind").select_option("hammer")
    item.get_by_role("button", name="Upload").click()
    item.locator(".preview").wait_for(timeout=WAIT_MS)
    ds_id = item.get_attribute("data-dataset-id")
    assert http.get(f"{server}/api/v1/datasets/{ds_id}").json()["kind"] == "hammer"
    _drop(page, "never.csv", b"time,force\n0,1\n")
    gone = page.locator('.upload-item[data-file="never.csv"]')
    gone.get_by_role("button", name="Remove").click(timeout=WAIT_MS)
    assert gone.count() == 0
    assert http.get(f"{server}/api/v1/datasets", params={"q": "never.csv"}).json()["total"] == 0


def test_a_file_already_stored_is_named_with_a_link_and_stored_again_only_when_confirmed(page, server):
    content = b"time,force,acc\n0,0,0\n0.001,7,1\n0.002,2,5\n0.003,1,4\n"
    first = http.post(f"{server}/api/v1/datasets", data={"kind": "hammer", "name": "stored-hit"},
                      files={"file": ("stored-hit.csv", content, "text/csv")}).json()
    page.expected_statuses = {409}  # the first try is refused on purpose: nothing is stored before the person says so
    page.goto("/datasets")
    page.select_option("#upload-kind", "hammer")
    _drop(page, "same-hit.csv", content)
    item = page.locator('.upload-item[data-file="same-hit.csv"][data-state="duplicate"]')
    item.wait_for(timeout=WAIT_MS)
    note = item.locator(".duplicate-note")
    assert f"dataset {first['id']} (stored-hit, hammer)" in note.inner_text()
    assert note.locator("a").get_attribute("href") == f"/datasets/{first['id']}"
    same = {"params": {"q": "same-hit.csv"}}
    assert http.get(f"{server}/api/v1/datasets", **same).json()["total"] == 0
    item.get_by_role("button", name="Upload it again").click()
    page.locator('.upload-item[data-file="same-hit.csv"] .preview').wait_for(timeout=WAIT_MS)
    again = http.get(f"{server}/api/v1/datasets", **same).json()["items"]
    assert len(again) == 1 and again[0]["sha256"] == first["sha256"] and again[0]["id"] != first["id"]


def test_configuration_fields_apply_to_one_drop_and_meta_is_edited_in_the_preview(page, server):
    page.goto("/datasets")
    page.select_option("#upload-kind", "sweep_sine")
    page.fill("#upload-zg", "0.15")
    page.fill("#upload-xg", "0.2")
    page.fill("#upload-outputs", "acc")
    _drop(page, "config-run.csv", b"time,force,acc\n0,0,0\n0.001,5,1\n0.002,3,2\n0.003,1,1\n")
    item = page.locator('.upload-item[data-file="config-run.csv"]')
    item.locator(".meta-editor").wait_for(timeout=WAIT_MS)
    assert page.input_value("#upload-zg") == "" and page.input_value("#upload-xg") == ""  # not sticky
    assert page.input_value("#upload-outputs") == ""
    ds_id = item.get_attribute("data-dataset-id")
    ds = http.get(f"{server}/api/v1/datasets/{ds_id}").json()
    assert ds["meta"]["Z_g"] == 0.15 and ds["meta"]["X_g"] == 0.2 and ds["meta"]["outputs"] == ["acc"]
    assert any("meta.inputs" in w for w in ds["warnings"])
    # The warning can be acted on right there.
    item.locator('.meta-editor input[name="inputs"]').fill("force")
    item.get_by_role("button", name="Save metadata").click()
    item.locator(".meta-editor .status.ok").wait_for(timeout=WAIT_MS)
    assert http.get(f"{server}/api/v1/datasets/{ds_id}").json()["meta"]["inputs"] == ["force"]


def test_dataset_page_edits_inputs_outputs_and_other_meta(page, server):
    r = http.post(f"{server}/api/v1/datasets", data={"kind": "sweep_sine", "meta": '{"Z_g": 0.1, "operator": "kim"}'},
                  files={"file": ("page-meta.csv", b"time,force,acc\n0,0,0\n0.001,5,1\n0.002,3,2\n")})
    ds = r.json()
    page.goto(f"/datasets/{ds['id']}")
    page.fill('#meta-form input[name="inputs"]', "force")
    page.fill('#meta-form input[name="outputs"]', "acc")
    page.fill('#meta-form input[name="Z_g"]', "")
    page.locator(".other-meta summary").click()
    page.fill('#meta-form textarea[name="other_meta"]', '{"operator": "lee", "run": 3}')
    page.click("#meta-form button[type=submit]")
    page.wait_for_selector("#meta-status.ok", timeout=WAIT_MS)
    meta = http.get(f"{server}/api/v1/datasets/{ds['id']}").json()["meta"]
    assert meta["inputs"] == ["force"] and meta["outputs"] == ["acc"] and "Z_g" not in meta
    assert meta["operator"] == "lee" and meta["run"] == 3
