"""The import step's server side: the proposal for a file's first bytes, and uploads that send
only the file and the kind (the proposal applied as it stands) or the settings themselves."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.api.helpers import store_counts, upload
from tests.ingest.exports import all_exports
from tests.real_data import real_file, real_files
from tests.tolerances import UNIT_SCALING_RTOL

EXPORTS = all_exports()
HEAD = 1 << 20


def _propose(client, name: str, content: bytes, **form):
    data = {"size": str(len(content)), **{k: (json.dumps(v) if isinstance(v, dict) else v) for k, v in form.items()}}
    return client.post("/api/v1/datasets/proposal", data=data, files={"file": (name, content[:HEAD], "application/octet-stream")})


@pytest.mark.parametrize("export", EXPORTS, ids=[e.name for e in EXPORTS])
def test_the_proposal_of_the_head_is_what_the_upload_stores(client, session, export) -> None:
    before = store_counts(session)
    r = _propose(client, export.name, export.content)
    assert r.status_code == 200, r.text
    proposal = r.json()
    assert store_counts(session) == before  # a preview stores nothing
    settings = dict(proposal["settings"])
    kind = proposal["kind"] or export.kind
    if export.rename:  # what a user changes: one column's name
        assert proposal["kind"] != export.kind or proposal["problem"]
        kind = export.kind
        columns = settings["columns"]
        for position, name in export.rename.items():
            columns[position]["name"] = name
        proposal = _propose(client, export.name, export.content, kind=kind, settings={"columns": columns}).json()
        settings = proposal["settings"]
    assert proposal["problem"] is None and proposal["kind"] == export.kind
    assert [c["name"] for c in proposal["columns"]] == list(export.si)
    first = {c["name"]: [row[j] for row in proposal["rows"]] for j, c in enumerate(proposal["columns"])}
    for name, values in export.si.items():
        np.testing.assert_array_equal(first[name], values[: len(first[name])])
    assert proposal["lines"] and len(proposal["rows_text"]) == len(proposal["rows"]) > 0
    # the upload with the proposal's settings stores what the preview showed
    stored = upload(client, export.content, filename=export.name, kind=kind, settings=json.dumps(settings)).json()
    assert [c["name"] for c in stored["channels"]] == list(export.si)
    assert stored["import_settings"]["settings"] == settings


def test_an_upload_with_the_file_and_the_kind_says_what_was_detected(client) -> None:
    export = next(e for e in EXPORTS if e.name == "impact_point3.txt")
    r = upload(client, export.content, filename=export.name, kind="hammer")
    assert r.status_code == 201, r.text
    record = r.json()["import_settings"]
    assert record["format"] == "csv" and record["given"] == []
    assert {"delimiter", "skip_lines", "header", "time_column"} <= set(record["detected"])
    assert record["settings"]["skip_lines"] == 10 and record["settings"]["delimiter"] == "\t"
    assert r.json()["meta"]["csv"]["comments"][0] == "Vendor: Dytran Impulse Analyzer"


def test_a_proposal_names_the_problem_and_keeps_the_lines(client, session) -> None:
    body = b"time,force,acc\n0,1,2\n0.001,1,x\n0.002,1,2\n"
    r = _propose(client, "bad.csv", body, kind="hammer")
    assert r.status_code == 200
    proposal = r.json()
    assert proposal["problem"]["detail"] == "line 3, column 'acc': 'x' is not a number" and proposal["rows"] == []
    assert proposal["lines"][:2] == ["time,force,acc", "0,1,2"]
    # the upload of the same file is refused with the same words, and nothing is stored
    before = store_counts(session)
    r = upload(client, body, filename="bad.csv", kind="hammer")
    assert r.status_code == 422 and r.json()["detail"] == proposal["problem"]["detail"]
    assert store_counts(session) == before


def test_the_kind_is_proposed_from_the_columns_on_the_server(client) -> None:
    cases = [
        ("points.csv", b"axis,velocity [m/s],force [N]\ny1,0.01,40\ny1,-0.01,-40\n", "friction"),
        ("raw-run.csv", b"time,axis,position,force\n0,1,0,30\n0.001,1,0.00001,31\n", "friction"),
        ("hit.csv", b"time,force,acc\n0,0,0\n0.001,5,1\n", "hammer"),
        ("chirp-run.csv", b"time,force,acc\n0,0,0\n0.001,5,1\n", "sweep_sine"),
        ("numbered.csv", b"t,acc(1),acc(2)\n0,1,2\n0.001,2,3\n", "sweep_sine"),
        ("tab-or-comma.txt", b"time\tforce\tacc,1\n0\t1\t2\n0.001\t1\t2\n", "hammer"),
    ]
    for name, body, kind in cases:
        proposal = _propose(client, name, body).json()
        assert proposal["kind"] == kind, (name, proposal["kind_reason"])
    names = [c["name"] for c in _propose(client, "numbered.csv", cases[4][1]).json()["columns"]]
    assert names == ["time", "acc(1)", "acc(2)"]  # not acc in unit "1"


def test_bad_settings_and_formats_are_4xx(client) -> None:
    assert _propose(client, "a.csv", b"time,a\n0,1\n", settings={"delimiter": "::"}).status_code == 422
    assert _propose(client, "a.xlsx", b"PK\x03\x04" + bytes(60)).status_code == 415
    assert _propose(client, "a.csv", b"").status_code == 422
    r = upload(client, b"time,a\n0,1\n", kind="sweep_sine", settings="{not json")
    assert r.status_code == 422 and "settings must be a JSON object" in r.json()["detail"]
    r = upload(client, b"time,a\n0,1\n", kind="sweep_sine", settings=json.dumps({"skip_lines": -1}))
    assert r.status_code == 422 and "settings.skip_lines" in r.json()["detail"]


def test_a_large_file_is_previewed_from_its_head(client) -> None:
    body = b"time [s],u [V]\n" + b"".join(b"%d.%03d,%d\n" % (k // 1000, k % 1000, k % 7) for k in range(400_000))
    assert len(body) > 3 * HEAD
    proposal = _propose(client, "long.csv", body).json()
    assert proposal["complete"] is False and proposal["kind"] == "sweep_sine" and proposal["problem"] is None
    assert proposal["rows"][3] == [0.003, 3.0]


def _stored(client, ds: dict, names: list[str]) -> dict[str, np.ndarray]:
    body = client.get(f"/api/v1/datasets/{ds['id']}/data", params={"channels": names, "max_points": 1_000_000}).json()
    return {n: np.asarray(body["channels"][n], dtype=np.float64) for n in names}


def test_the_real_friction_runs_go_in_with_the_file_and_the_proposed_kind(client) -> None:
    """FrictionModels.jl's two runs (tests/data/real/friction): the kind proposed is friction, the
    upload sends the file and that kind only, and the stored channels are the file's columns in SI
    (read here with numpy, the units by hand: uN -> 1e-6 N, mm -> 1e-3 m)."""
    cases = {
        "friction/test_data_1.csv": (",", {"time": (0, 1.0), "velocity": (1, 1.0), "normal": (2, 1.0), "force": (3, 1.0)}),
        "friction/test_data_2.txt": ("\t", {"time": (0, 1.0), "normal": (1, 1e-6), "position": (2, 1e-3), "force": (3, 1e-6)}),
    }
    for relative, (delimiter, expected) in cases.items():
        path = real_file(relative)
        content = path.read_bytes()
        proposal = _propose(client, path.name, content).json()
        assert proposal["kind"] == "friction" and proposal["problem"] is None, (relative, proposal["kind_reason"], proposal["problem"])
        assert proposal["settings"]["axis"] == "y1" and "axis" in proposal["detected"]
        r = upload(client, content, filename=path.name, kind=proposal["kind"])
        assert r.status_code == 201, r.text
        ds = r.json()
        assert ds["import_settings"]["given"] == []
        assert any("no axis column" in w for w in ds["warnings"])
        written = np.loadtxt(path, delimiter=delimiter, skiprows=1)
        stored = _stored(client, ds, [*expected, "axis"])
        for name, (column, factor) in expected.items():
            np.testing.assert_allclose(stored[name], written[:, column] * factor, rtol=UNIT_SCALING_RTOL, atol=0, err_msg=name)
        np.testing.assert_array_equal(stored["axis"], np.ones(len(written)))


def test_the_real_beam_frfs_are_proposed_as_frfs_and_ask_only_for_the_frequency_step(client) -> None:
    """The beam FRFs (one complex literal a line, 0..1000 Hz at 1 Hz per tests/data/real/README.md):
    the file holds no frequency, so the proposal is kind frf with a problem naming the frequency
    step; with that one setting, the upload stores every value as Python's complex() reads it."""
    for path in real_files("beam-frf", "meas_point_*.txt"):
        content = path.read_bytes()
        proposal = _propose(client, path.name, content).json()
        assert proposal["kind"] == "frf" and "frequency step" in proposal["problem"]["detail"]
        assert proposal["lines"][0] == content.decode().splitlines()[0]
        assert "frequency_step" in proposal["settings"]
        proposal = _propose(client, path.name, content, settings={"frequency_step": 1.0}).json()
        assert proposal["problem"] is None
        r = upload(client, content, filename=path.name, kind="frf", settings=json.dumps({"frequency_step": 1.0}))
        assert r.status_code == 201, r.text
        ds = r.json()
        values = np.array([complex(line) for line in content.decode().split()])
        name = path.stem
        stored = _stored(client, ds, ["frequency", f"{name}_re", f"{name}_im"])
        np.testing.assert_array_equal(stored["frequency"], np.arange(len(values), dtype=np.float64))
        np.testing.assert_array_equal(stored[f"{name}_re"], values.real)
        np.testing.assert_array_equal(stored[f"{name}_im"], values.imag)


def test_a_tdms_file_of_several_groups_is_proposed_with_its_groups_to_choose_from(client, session, tmp_path) -> None:
    from tests.ingest.writers import write_tdms

    t = np.arange(200) * 1e-3
    clock = {"wf_increment": 1e-3, "wf_start_offset": 0.0}
    path = tmp_path / "two_tasks.tdms"
    write_tdms(path, {"Notes": {"operator": (np.array(["ada", "bob"]), {})},
                      "Impact": {"force": (np.sin(t), {"unit_string": "N", **clock}), "acc": (np.cos(t), {"unit_string": "m/s^2", **clock})},
                      "Sweep": {"force": (2 * np.sin(t), {"unit_string": "N", **clock}), "acc": (np.cos(t), {"unit_string": "m/s^2", **clock})}})
    content = path.read_bytes()
    proposal = _propose(client, path.name, content, kind="hammer").json()
    assert proposal["problem"] is None and proposal["choices"] == {"group": ["Notes", "Impact", "Sweep"]}
    assert proposal["settings"]["group"] == "Impact" and "group" in proposal["detected"]  # the first with numbers
    assert any("'Sweep'" in w for w in proposal["warnings"])
    chosen = _propose(client, path.name, content, kind="hammer", settings={"group": "Sweep"}).json()
    assert chosen["settings"]["group"] == "Sweep" and "group" in chosen["given"] and chosen["choices"]["group"][2] == "Sweep"
    force = [c["name"] for c in chosen["columns"]].index("force")
    assert [row[force] for row in chosen["rows"]] == (2 * np.sin(t))[: len(chosen["rows"])].tolist()
    # the upload with the file and the kind stores what was proposed, and says so
    stored = upload(client, content, filename=path.name, kind="hammer").json()
    assert stored["meta"]["tdms"]["group"] == "Impact" and "group" in stored["import_settings"]["detected"]
    assert any("'Sweep'" in w for w in stored["warnings"])
