"""The ``ddfs`` command as a user runs it: a real process, a real database."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from sqlalchemy import func, select

from ddfs.ingest import measurement_to_csv
from ddfs.science.measurement import Measurement
from ddfs.storage.database import make_engine, make_session_factory
from ddfs.storage import datasets as repo
from ddfs.storage import blobs
from ddfs.storage.models import Base, Dataset, Rig, RigRevision
from tests.api.helpers import sweep_csv

BOTH = ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)]


def ddfs(*args: str, url: str, data_dir, check=True) -> subprocess.CompletedProcess:
    env = dict(os.environ, DDFS_DATABASE_URL=url, DDFS_DATA_DIR=str(data_dir))
    r = subprocess.run([sys.executable, "-m", "ddfs.cli", *args], env=env, capture_output=True, text=True, timeout=300)
    if check and r.returncode != 0:
        raise AssertionError(f"ddfs {' '.join(args)} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return r


def _archive(tmp_path):
    folder = tmp_path / "archive" / "zg150"
    folder.mkdir(parents=True)
    for i in range(3):
        (folder / f"sweep_{i}.csv").write_bytes(sweep_csv(n=300, seed=i)[0])
    (folder / "broken.csv").write_bytes(b"time,u1\n0,1\n0,2\n")  # duplicate time stamps
    return folder.parent


@pytest.mark.parametrize("fresh_db_url", BOTH, indirect=True)
def test_migrate_then_import_a_folder_twice(fresh_db_url, tmp_path):
    ddfs("migrate", url=fresh_db_url, data_dir=tmp_path)
    archive = _archive(tmp_path)
    meta = json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"], "Z_g": 0.15})
    r = ddfs("import", str(archive), "--kind", "sweep_sine", "--meta", meta, "--tags", "archive", url=fresh_db_url, data_dir=tmp_path, check=False)
    assert r.returncode == 1  # one bad file
    assert "3 imported, 0 skipped, 1 failed" in r.stdout
    assert "broken.csv" in r.stderr
    again = ddfs("import", str(archive), "--kind", "sweep_sine", "--meta", meta, url=fresh_db_url, data_dir=tmp_path, check=False)
    assert "0 imported, 3 skipped, 1 failed" in again.stdout
    engine = make_engine(fresh_db_url)
    with make_session_factory(engine)() as s:
        assert s.scalar(select(func.count()).select_from(Dataset)) == 3
    engine.dispose()


@pytest.mark.parametrize("target", BOTH)
def test_export_from_sqlite_restore_elsewhere(tmp_path, target, request):
    source_url = f"sqlite:///{tmp_path / 'source.db'}"
    ddfs("migrate", url=source_url, data_dir=tmp_path)
    engine = make_engine(source_url)
    factory = make_session_factory(engine)
    content, cols = sweep_csv(n=500)
    from ddfs.services import downloads, uploads
    from ddfs.services import rigs as rsvc

    with factory.begin() as s:
        rig = rsvc.create_paper_preset(session=s)
        rsvc.patch(session=s, rig_id=rig.id, name=None, description=None, parameters={"Z_g": 0.3}, note="raised")
        rig_id = rig.id
    (tmp_path / "s.csv").write_bytes(content)
    (tmp_path / "tmp").mkdir(exist_ok=True)
    ds, _ = uploads.import_file(factory=factory, path=tmp_path / "s.csv", kind="sweep_sine", tmp_dir=tmp_path / "tmp",
                             max_bytes=10**8, rig_id=rig_id, tags=["t1"], meta={"inputs": ["u1"], "outputs": ["y1"]})
    ds_id = ds.id
    # a dataset a job made: its channels and no original file
    made = Measurement.from_arrays({"time": cols["time"], "y1": cols["y1"] * 2}, units={"time": "s", "y1": "m"})
    with factory.begin() as s:
        made_id = repo.create(s, kind="sweep_sine", name="made by a job", fmt="derived", original_filename="job.csv", original=None,
                              original_sha256=None, measurement=made, meta={"inputs": ["time"], "outputs": ["y1"]}).id
    engine.dispose()
    backup = tmp_path / "backup.zip"
    ddfs("export", str(backup), url=source_url, data_dir=tmp_path)

    if target == "sqlite":
        target_url = f"sqlite:///{tmp_path / 'target.db'}"
        cleanup = None
    else:
        from tests.conftest import _create_pg_database, _drop_pg_database

        target_url, admin = _create_pg_database("ddfs_restore")
        cleanup = lambda: _drop_pg_database(admin, target_url)  # noqa: E731
    try:
        ddfs("restore", str(backup), url=target_url, data_dir=tmp_path)
        engine = make_engine(target_url)
        with make_session_factory(engine)() as s:
            rig = s.get(Rig, rig_id)
            assert rig.current_revision == 2
            assert s.scalar(select(func.count()).select_from(RigRevision)) == 2
            ds = repo.get(s, ds_id)
            assert [t.tag for t in ds.tags] == ["t1"]
            np.testing.assert_array_equal(repo.load_channels(s, ds, ["y1"])["y1"], cols["y1"])
            assert blobs.read(s, ds.sha256) == content
            assert repo.get(s, made_id).sha256 is None
        assert b"".join(downloads.csv_chunks(make_session_factory(engine), made_id)) == measurement_to_csv(made)
        with make_session_factory(engine)() as s:
            # New rows after a restore get fresh ids (sequences moved past the restored ones).
            from ddfs.services import rigs as rsvc

            new = rsvc.create_paper_preset(session=s)
            s.flush()
            assert new.id > rig_id
            s.rollback()
        # Restoring twice is refused: the target is not empty.
        again = ddfs("restore", str(backup), url=target_url, data_dir=tmp_path, check=False)
        assert again.returncode == 1 and "not empty" in again.stderr
        engine.dispose()
    finally:
        if cleanup:
            cleanup()


def test_a_meta_shaped_like_a_binary_reference_restores_as_it_was(tmp_path):
    """A JSON document is restored as it was exported, even one shaped like the archive's
    reference to a binary entry ({"$binary": name}): any user may give a dataset that meta
    (a PATCH removes the other keys), and the export then wrote a backup no restore took."""
    source_url = f"sqlite:///{tmp_path / 'source.db'}"
    ddfs("migrate", url=source_url, data_dir=tmp_path)
    engine = make_engine(source_url)
    made = Measurement.from_arrays({"time": np.arange(4.0), "y1": np.ones(4)}, units={"time": "s", "y1": "m"})
    metas = [{"$binary": "binary/blob_chunks/0.data"}, {"$binary": "not an entry"}]
    with make_session_factory(engine).begin() as s:
        ids = [repo.create(s, kind="sweep_sine", name=f"odd meta {k}", fmt="derived", original_filename="job.csv", original=None,
                           original_sha256=None, measurement=made, meta=meta).id for k, meta in enumerate(metas)]
    engine.dispose()
    backup = tmp_path / "backup.zip"
    ddfs("export", str(backup), url=source_url, data_dir=tmp_path)
    target_url = f"sqlite:///{tmp_path / 'target.db'}"
    ddfs("restore", str(backup), url=target_url, data_dir=tmp_path)
    engine = make_engine(target_url)
    with make_session_factory(engine)() as s:
        assert [repo.get(s, i).meta for i in ids] == metas
        np.testing.assert_array_equal(repo.load_channels(s, repo.get(s, ids[0]), ["y1"])["y1"], np.ones(4))
    engine.dispose()


def _edited_backup(backup, edited, table: str, edit) -> None:
    """``backup`` with ``edit(doc)`` applied to each row of ``table``, written to ``edited``; an
    edit that returns a str writes that line as it is (JSON text json.dumps does not write)."""
    import zipfile

    with zipfile.ZipFile(backup) as src, zipfile.ZipFile(edited, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.startswith(f"tables/{table}"):
                docs = [json.loads(line) for line in data.splitlines()]
                data = b"".join((e if isinstance(e := edit(d), str) else json.dumps(e)).encode() + b"\n" for d in docs)
            dst.writestr(info, data)


#: A number no exported row holds, written over by the text of a number json.dumps does not write.
SENTINEL = "0.123456789"


def _with_number(doc: dict, key: str, value, number: str) -> str:
    """``doc`` with ``value`` at ``key`` as one JSON line, the :data:`SENTINEL` in it written as ``number``."""
    line = json.dumps({**doc, key: value})
    assert line.count(SENTINEL) == 1, line
    return line.replace(SENTINEL, number)


@pytest.mark.parametrize("edit, said", [
    (lambda d: {**d, "colour": "red"}, "row 1 of datasets: columns this database does not have: colour"),
    (lambda d: {k: v for k, v in d.items() if k != "name"}, "row 1 of datasets: no value for name"),
    # json.dumps writes NaN and Infinity, json.loads takes them: PostgreSQL would store both (0010)
    (lambda d: {**d, "x_g": float("nan")}, "row 1 of datasets: its x_g holds NaN, not a finite number"),
    (lambda d: {**d, "sample_rate": float("inf")}, "row 1 of datasets: its sample_rate holds Infinity, not a finite number"),
    # in a JSON column too: SQLite kept the text NaN, which no strict JSON reader takes; PostgreSQL
    # refused it with a database error, not a RestoreError (review finding 5)
    (lambda d: {**d, "meta": {"note": float("nan")}}, "row 1 of datasets: its meta holds NaN, not a finite number"),
    (lambda d: {**d, "meta": {"peaks": [1.0, float("-inf")]}}, "row 1 of datasets: its meta holds -Infinity, not a finite number"),
    # a number beyond a float's range: json.loads reads it as inf without a constant (parse_constant never sees it)
    (lambda d: _with_number(d, "x_g", float(SENTINEL), "1e400"), "row 1 of datasets: its x_g holds 1e400 (inf as a float), not a finite number"),
    (lambda d: _with_number(d, "meta", {"peaks": [1.0, float(SENTINEL)]}, "-1e400"),
     "row 1 of datasets: its meta holds -1e400 (-inf as a float), not a finite number"),
], ids=["an unknown column", "a column missing", "a NaN configuration", "an infinite sample rate", "a NaN in meta",
        "a -inf deep in meta", "1e400 as a configuration", "-1e400 deep in meta"])
@pytest.mark.parametrize("target", BOTH)
def test_a_restore_refuses_a_row_of_other_columns_or_values_and_stores_nothing(tmp_path, edit, said, target):
    source_url = f"sqlite:///{tmp_path / 'source.db'}"
    ddfs("migrate", url=source_url, data_dir=tmp_path)
    engine = make_engine(source_url)
    made = Measurement.from_arrays({"time": np.arange(4.0), "y1": np.ones(4)}, units={"time": "s", "y1": "m"})
    with make_session_factory(engine).begin() as s:
        repo.create(s, kind="sweep_sine", name="one", fmt="derived", original_filename="job.csv", original=None,
                    original_sha256=None, measurement=made, meta={})
    engine.dispose()
    backup, edited = tmp_path / "backup.zip", tmp_path / "edited.zip"
    ddfs("export", str(backup), url=source_url, data_dir=tmp_path)
    _edited_backup(backup, edited, "datasets", edit)
    if target == "sqlite":
        target_url, cleanup = f"sqlite:///{tmp_path / 'target.db'}", None
    else:
        from tests.conftest import _create_pg_database, _drop_pg_database

        target_url, admin = _create_pg_database("ddfs_restore")
        cleanup = lambda: _drop_pg_database(admin, target_url)  # noqa: E731
    try:
        r = ddfs("restore", str(edited), url=target_url, data_dir=tmp_path, check=False)
        assert r.returncode == 1 and said in r.stderr and "Traceback" not in r.stderr, r.stderr
        engine = make_engine(target_url)
        with make_session_factory(engine)() as s:  # the restore is one transaction: the blobs before it are gone too
            assert {t.name: s.scalar(select(func.count()).select_from(t)) for t in Base.metadata.sorted_tables} == \
                {t.name: 0 for t in Base.metadata.sorted_tables}
        engine.dispose()
    finally:
        if cleanup:
            cleanup()


@pytest.mark.postgres
def test_export_from_postgresql_streams_its_blobs_and_restores_identical(tmp_path):
    """The export reads each table from a server-side cursor, with bytea in binary form (a
    plain cursor held the whole blob_chunks table client-side, hex-encoded). Originals of
    several chunks, exported from PostgreSQL and restored into SQLite, come back byte for
    byte; the restored database exports the same table entries."""
    import zipfile

    from tests.conftest import _create_pg_database, _drop_pg_database

    source_url, admin = _create_pg_database("ddfs_export")
    try:
        ddfs("migrate", url=source_url, data_dir=tmp_path)
        engine = make_engine(source_url)
        originals = [os.urandom(blobs.CHUNK_BYTES * 3 + 12345 * i) for i in range(3)]
        with make_session_factory(engine).begin() as s:
            shas = [blobs.put(s, data, codec="raw") for data in originals]
        engine.dispose()
        first = tmp_path / "from-pg.zip"
        ddfs("export", str(first), url=source_url, data_dir=tmp_path)
    finally:
        _drop_pg_database(admin, source_url)
    target_url = f"sqlite:///{tmp_path / 'target.db'}"
    ddfs("restore", str(first), url=target_url, data_dir=tmp_path)
    engine = make_engine(target_url)
    with make_session_factory(engine)() as s:
        assert [blobs.read(s, sha) for sha in shas] == originals
    engine.dispose()
    second = tmp_path / "from-sqlite.zip"
    ddfs("export", str(second), url=target_url, data_dir=tmp_path)
    with zipfile.ZipFile(first) as a, zipfile.ZipFile(second) as b:
        entries = [n for n in a.namelist() if n != "manifest.json"]
        assert entries == [n for n in b.namelist() if n != "manifest.json"]
        assert all(a.read(n) == b.read(n) for n in entries)
