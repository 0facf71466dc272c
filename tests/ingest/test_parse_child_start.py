"""What the parse children's fork server preloads so that a child does not import again what
running the parent's main module imports (multiprocessing runs it in every child)."""

from __future__ import annotations

import json
import sys
import types

import pytest

from ddfs.ingest import isolated


def _main(monkeypatch, module: types.ModuleType) -> None:
    monkeypatch.setitem(sys.modules, "__main__", module)


def test_a_script_main_preloads_the_modules_of_what_it_imported(monkeypatch):
    script = types.ModuleType("__main__")
    script.json, script.dumps, script.Settings = json, json.dumps, isolated.Isolation  # import json; from json import dumps; ...
    script.answer = 42
    _main(monkeypatch, script)
    assert isolated._main_imports() == ["ddfs.ingest.isolated", "json"]


def test_a_module_main_preloads_its_imports_but_not_itself(monkeypatch):
    import ddfs.cli

    _main(monkeypatch, ddfs.cli)  # as under `python -m ddfs.cli` (runpy warns when it finds the module imported)
    names = isolated._main_imports()
    assert "ddfs.cli" not in names
    assert {"ddfs.settings", "argparse"} <= set(names)


def test_no_main_module_preloads_nothing(monkeypatch):
    monkeypatch.delitem(sys.modules, "__main__")
    assert isolated._main_imports() == []


@pytest.mark.parametrize("value", [None, 1, "text"])
def test_plain_values_of_the_main_module_are_not_modules(monkeypatch, value):
    script = types.ModuleType("__main__")
    script.x = value
    _main(monkeypatch, script)
    assert isolated._main_imports() == []


def test_a_parse_beyond_the_slots_starts_once_the_file_is_whole_and_a_slot_is_free(tmp_path):
    """With one parse slot, a second upload arriving while the first is parsed starts no child
    at its first bytes; it is parsed once received, after the first parse gave its slot back."""
    from ddfs.ingest import DEFAULT_LIMITS
    from ddfs.services.spool import Spooled
    from ddfs.services.upload_parsing import PendingParse
    from tests.api.helpers import sweep_csv

    isolation = isolated.Isolation(memory_bytes=1 << 30, timeout_s=60.0, concurrent=1)
    files = []
    for i in range(2):
        path = tmp_path / f"upload-{i}"
        path.write_bytes(sweep_csv(n=300, seed=i)[0])
        files.append(Spooled(path, "-", path.stat().st_size))
    first = PendingParse(files[0].path, filename="a.csv", tmp_dir=tmp_path, limits=DEFAULT_LIMITS, isolation=isolation)
    second = PendingParse(files[1].path, filename="b.csv", tmp_dir=tmp_path, limits=DEFAULT_LIMITS, isolation=isolation)
    try:
        assert first._child is not None and second._child is None  # every slot taken: no second child yet
        meta = {"inputs": ["u1"], "outputs": ["y1", "y2"]}
        a = first.finish(spooled=files[0], kind="sweep_sine", meta=meta)
        b = second.finish(spooled=files[1], kind="sweep_sine", meta=meta)
        assert [c.length for c in a.parsed.measurement.channels] == [300] * 4 == [c.length for c in b.parsed.measurement.channels]
        assert a.encoded[-1].sha256 != b.encoded[-1].sha256  # each its own file (y2: noise of its own seed)
    finally:
        first.close()
        second.close()
    assert isolated.parse_slots(isolation).acquire(blocking=False)  # both slots' holders gave theirs back
    isolated.parse_slots(isolation).release()
