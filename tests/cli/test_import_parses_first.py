"""``ddfs import`` parses each file before its write transaction opens, as an upload does: while
the file is parsed (in the parse child, or in-process without isolation), another writer takes
SQLite's write lock at once. Before, the import held the lock across the parse, and every other
upload, PATCH and job submission waited behind it."""

from __future__ import annotations

import json
import sqlite3

import pytest
from sqlalchemy import func, select

from ddfs import cli
from ddfs.ingest import isolated
from ddfs.services import upload_parsing as service
from ddfs.settings import get_settings
from ddfs.storage.database import make_engine, make_session_factory
from ddfs.storage.models import Dataset
from tests.api.helpers import sweep_csv

META = json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"]})


@pytest.fixture(autouse=True)
def _settings_from_this_tests_environment():
    get_settings.cache_clear()  # the command reads the DDFS_* variables each test sets
    yield
    get_settings.cache_clear()


def _take_the_write_lock(db_path) -> None:
    """What every writer of the app does first (BEGIN IMMEDIATE), with no wait allowed: it
    raises ``database is locked`` when another connection holds a write transaction."""
    con = sqlite3.connect(db_path, timeout=0, isolation_level=None)
    try:
        con.execute("BEGIN IMMEDIATE")
        con.execute("COMMIT")
    finally:
        con.close()


@pytest.mark.parametrize("isolation", ["child", "in-process"])
def test_another_writer_is_not_blocked_while_an_import_parses(tmp_path, monkeypatch, capsys, isolation):
    db = tmp_path / "lab.db"
    monkeypatch.setenv("DDFS_DATABASE_URL", f"sqlite:///{db}")
    monkeypatch.setenv("DDFS_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("DDFS_PARSE_ISOLATION", "true" if isolation == "child" else "false")
    assert cli.main(["migrate"]) == 0
    (tmp_path / "in").mkdir()
    for i in range(2):
        (tmp_path / "in" / f"sweep_{i}.csv").write_bytes(sweep_csv(n=300, seed=i)[0])

    during_parse = []
    if isolation == "child":
        result = isolated.ParseChild.result

        def parsing(self):  # the server side of a parse: the child is at work meanwhile
            _take_the_write_lock(db)
            during_parse.append(self.filename)
            return result(self)

        monkeypatch.setattr(isolated.ParseChild, "result", parsing)
    else:
        parse_file = service.parse_file

        def parsing(path, **kwargs):
            _take_the_write_lock(db)
            during_parse.append(kwargs["filename"])
            return parse_file(path, **kwargs)

        monkeypatch.setattr(service, "parse_file", parsing)

    assert cli.main(["import", str(tmp_path / "in"), "--kind", "sweep_sine", "--meta", META]) == 0
    assert "2 imported, 0 skipped, 0 failed" in capsys.readouterr().out
    assert during_parse == ["sweep_0.csv", "sweep_1.csv"]
    # a second run parses nothing: every file is already stored
    assert cli.main(["import", str(tmp_path / "in"), "--kind", "sweep_sine", "--meta", META]) == 0
    assert "0 imported, 2 skipped, 0 failed" in capsys.readouterr().out
    assert len(during_parse) == 2
    engine = make_engine(f"sqlite:///{db}")
    with make_session_factory(engine)() as s:
        assert s.scalar(select(func.count()).select_from(Dataset)) == 2
    engine.dispose()
    assert not list((tmp_path / "data" / "tmp").glob("upload-*"))  # no spool or arrays file left


def test_a_bad_file_leaves_no_spool_file_and_the_rest_is_imported(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DDFS_DATABASE_URL", f"sqlite:///{tmp_path / 'lab.db'}")
    monkeypatch.setenv("DDFS_DATA_DIR", str(tmp_path / "data"))
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "a_broken.csv").write_bytes(b"time,u1\n0,1\n0,2\n")  # duplicate time stamps
    (tmp_path / "in" / "b_sweep.csv").write_bytes(sweep_csv(n=300, seed=3)[0])
    assert cli.main(["import", str(tmp_path / "in"), "--kind", "sweep_sine", "--meta", META]) == 1
    captured = capsys.readouterr()
    assert "1 imported, 0 skipped, 1 failed" in captured.out and "a_broken.csv" in captured.err
    assert not list((tmp_path / "data" / "tmp").glob("upload-*"))
