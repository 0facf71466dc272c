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
