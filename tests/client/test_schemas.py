"""The client cannot drift from the server: its models are generated from the server's
OpenAPI document and every call it makes is one the document declares."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ddfs.client import CALLS, codegen

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "backend" / "ddfs" / "client" / "models.py"
REGENERATE = ".venv/bin/python -m ddfs.client.codegen openapi.json -o backend/ddfs/client/models.py"


@pytest.fixture(scope="module")
def openapi(tmp_path_factory) -> dict:
    """The app's OpenAPI document with the built-in job kinds only (no DDFS_JOB_PLUGINS): built in
    a process of its own, so that a plugin kind another test registered here is not in it."""
    tmp = tmp_path_factory.mktemp("openapi")
    env = {k: v for k, v in os.environ.items() if not k.startswith("DDFS_")}
    env["PYTHONPATH"] = str(REPO / "backend")
    code = ("import json, sys; from ddfs.app import create_app; from ddfs.settings import Settings; "
            f"app = create_app(Settings(database_url='sqlite:///{tmp}/x.db', data_dir='{tmp}')); "
            "sys.stdout.write(json.dumps(app.openapi()))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300, check=True)
    return json.loads(out.stdout)


def test_the_models_are_generated_from_the_current_schemas(openapi, tmp_path):
    generated = codegen.generate(openapi)
    if generated != MODELS.read_text(encoding="utf-8"):
        (tmp_path / "openapi.json").write_text(json.dumps(openapi))
        pytest.fail(f"backend/ddfs/client/models.py is not what the API's schemas give; regenerate it from a server's "
                    f"/openapi.json: {REGENERATE} (this run's document: {tmp_path / 'openapi.json'})")


def test_every_call_of_the_client_is_declared_by_the_server(openapi):
    paths = openapi["paths"]
    for name, call in CALLS.items():
        assert call.path in paths, f"{name}: {call.path} is not a path of the API"
        operation = paths[call.path].get(call.method.lower())
        assert operation is not None, f"{name}: {call.method} {call.path} is not an operation of the API"
        declared = {p["name"] for p in operation.get("parameters", [])}
        for content in (operation.get("requestBody") or {}).get("content", {}).values():
            declared |= set((content.get("schema") or {}).get("properties", {}))
        missing = set(call.params) - declared
        assert not missing, f"{name}: {call.method} {call.path} declares no parameter {sorted(missing)}"


def test_the_client_imports_none_of_the_server():
    code = ("import sys, ddfs.client; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('fastapi', 'starlette', 'sqlalchemy', 'psycopg', 'procrastinate', "
            "'numba', 'scipy') or (m.startswith('ddfs.') and not m.startswith('ddfs.client'))))")
    out = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(REPO / "backend")}, capture_output=True,
                         text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout
