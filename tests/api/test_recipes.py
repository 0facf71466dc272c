"""Import recipes: saved under a name, listed, versioned like a rig, and applied again to a
whole folder of one instrument's exports, by the API (a form field naming the recipe, or the
settings themselves) and by ``ddfs import --recipe``."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.api.helpers import upload
from tests.tolerances import UNIT_CONVERSION_RTOL

# One instrument's export: a 3-line preamble, German names, a units row, decimal commas.
_PREAMBLE = "Messgeraet: DAQ-7\nKanal-Setup: B\nKommentar: Lauf {run}\n"


def _export(run: int, n: int = 50) -> tuple[bytes, np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.002
    force = np.round(100.0 * np.sin(run + t * 40.0), 3)
    acc = np.round(np.cos(run + t * 40.0), 4)
    rows = "".join(f"{a:.3f}\t{b:.3f}\t{c:.4f}\n".replace(".", ",") for a, b, c in zip(t, force, acc))
    text = _PREAMBLE.format(run=run) + "Zeit\tAnregung\tAntwort\ns\tN\tg\n" + rows
    return text.encode(), force, acc


RECIPE = {"delimiter": "\t", "decimal": ",", "skip_lines": 3, "header": True, "units_row": True,
          "columns": [{"name": "time", "unit": "s"}, {"name": "force", "unit": "N"}, {"name": "acc_1", "unit": "g"}]}


def test_a_recipe_is_saved_listed_and_versioned(client) -> None:
    r = client.post("/api/v1/recipes", json={"name": "DAQ-7 export", "kind": "hammer", "settings": RECIPE})
    assert r.status_code == 201, r.text
    recipe = r.json()
    assert recipe["revision"] == 1 and recipe["settings"] == RECIPE and recipe["kind"] == "hammer"
    assert client.post("/api/v1/recipes", json={"name": "DAQ-7 export", "settings": {}}).status_code == 409
    listed = client.get("/api/v1/recipes").json()
    assert listed["total"] == 1 and listed["items"][0]["name"] == "DAQ-7 export"
    changed = {**RECIPE, "skip_lines": 4}
    r = client.patch(f"/api/v1/recipes/{recipe['id']}", json={"settings": changed, "note": "firmware 2 writes one more line"})
    assert r.json()["revision"] == 2 and r.json()["settings"]["skip_lines"] == 4
    same = client.patch(f"/api/v1/recipes/{recipe['id']}", json={"settings": changed})
    assert same.json()["revision"] == 2  # the same settings are no new revision
    revisions = client.get(f"/api/v1/recipes/{recipe['id']}/revisions").json()
    assert [(v["revision"], v["settings"]["skip_lines"], v["note"]) for v in revisions] == [
        (2, 4, "firmware 2 writes one more line"), (1, 3, "created")]
    bad = client.post("/api/v1/recipes", json={"name": "bad", "settings": {"decimal": ";"}})
    assert bad.status_code == 422 and "settings.decimal" in bad.json()["detail"]
    assert client.post("/api/v1/recipes", json={"name": "bad", "kind": "nope", "settings": {}}).status_code == 422
    assert client.delete(f"/api/v1/recipes/{recipe['id']}").status_code == 204
    assert client.get(f"/api/v1/recipes/{recipe['id']}").status_code == 404


def test_a_recipe_named_in_the_upload_reads_every_file_of_the_export(client) -> None:
    recipe = client.post("/api/v1/recipes", json={"name": "DAQ-7", "kind": "hammer", "settings": RECIPE}).json()
    for run in range(3):
        content, force, acc = _export(run)
        r = upload(client, content, filename=f"lauf_{run}.txt", kind="hammer", recipe="DAQ-7")
        assert r.status_code == 201, r.text
        ds = r.json()
        assert [c["name"] for c in ds["channels"]] == ["time", "force", "acc_1"]
        data = client.get(f"/api/v1/datasets/{ds['id']}/data", params={"channels": "force,acc_1"}).json()["channels"]
        np.testing.assert_array_equal(data["force"], force)
        np.testing.assert_allclose(data["acc_1"], acc * 9.80665, rtol=UNIT_CONVERSION_RTOL)
        record = ds["import_settings"]
        assert record["recipe"] == {"id": recipe["id"], "name": "DAQ-7", "revision": 1}
        assert set(RECIPE) <= set(record["given"])
    # a setting given beside the recipe wins over it
    content, force, _ = _export(9)
    ds = upload(client, content, filename="lauf_9.txt", kind="hammer", recipe="DAQ-7",
                settings=json.dumps({"columns": [{"name": "time", "unit": "s"}, {"name": "force", "unit": "kN"}, "acc_1"]})).json()
    data = client.get(f"/api/v1/datasets/{ds['id']}/data", params={"channels": "force"}).json()["channels"]
    np.testing.assert_allclose(data["force"], force * 1e3, rtol=UNIT_CONVERSION_RTOL)
    r = upload(client, content, filename="x.txt", kind="hammer", recipe="no such recipe")
    assert r.status_code == 422 and "no import recipe named 'no such recipe'" in r.json()["detail"]


def test_the_proposal_applies_a_recipe(client) -> None:
    client.post("/api/v1/recipes", json={"name": "DAQ-7b", "kind": "hammer", "settings": RECIPE})
    content, force, _ = _export(1)
    proposal = client.post("/api/v1/datasets/proposal", data={"recipe": "DAQ-7b"},
                           files={"file": ("lauf_1.txt", content)}).json()
    assert proposal["kind"] == "hammer" and proposal["recipe"]["name"] == "DAQ-7b"
    assert set(RECIPE) <= set(proposal["given"]) and proposal["problem"] is None
    np.testing.assert_array_equal([row[1] for row in proposal["rows"]], force[: len(proposal["rows"])])


@pytest.mark.parametrize("fresh_db_url", ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)], indirect=True)
def test_ddfs_import_applies_a_recipe_to_a_folder(fresh_db_url, tmp_path) -> None:
    env = dict(os.environ, DDFS_DATABASE_URL=fresh_db_url, DDFS_DATA_DIR=str(tmp_path))

    def ddfs(*args):
        return subprocess.run([sys.executable, "-m", "ddfs.cli", *args], env=env, capture_output=True, text=True, timeout=300)

    saved = ddfs("recipe", "save", "DAQ-7", "--kind", "hammer", "--settings", json.dumps(RECIPE))
    assert saved.returncode == 0, saved.stderr
    assert "revision 1" in saved.stdout
    folder = tmp_path / "export"
    folder.mkdir()
    for run in range(3):
        (folder / f"lauf_{run}.txt").write_bytes(_export(run)[0])
    r = ddfs("import", str(folder), "--recipe", "DAQ-7")  # the kind is the recipe's
    assert r.returncode == 0, r.stderr
    assert "3 imported, 0 skipped, 0 failed" in r.stdout
    listed = ddfs("recipe", "list")
    assert "DAQ-7" in listed.stdout and "kind hammer, revision 1" in listed.stdout
    again = ddfs("recipe", "save", "DAQ-7", "--settings", json.dumps({**RECIPE, "skip_lines": 4}))
    assert "revision 2" in again.stdout
    assert json.loads(ddfs("recipe", "show", "DAQ-7").stdout)["settings"]["skip_lines"] == 4
    unknown = ddfs("import", str(folder), "--recipe", "nope")
    assert unknown.returncode == 2 and "no import recipe named 'nope'" in unknown.stderr

    from sqlalchemy import select

    from ddfs.storage.database import make_engine, make_session_factory
    from ddfs.storage.models import Dataset

    engine = make_engine(fresh_db_url)
    with make_session_factory(engine)() as s:
        records = [ds.meta["import_settings"] for ds in s.scalars(select(Dataset))]
    engine.dispose()
    assert len(records) == 3 and all(r["recipe"]["name"] == "DAQ-7" and r["recipe"]["revision"] == 1 for r in records)
