"""Property-based fuzzing of every documented endpoint from the OpenAPI schema (schemathesis),
in process against the ASGI app on a migrated SQLite file: whatever the input, never a 500.
Bounded: a fixed number of examples per operation, no network."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error

from ddfs.settings import Settings
from ddfs.storage.database import make_engine
from ddfs.storage.migrate import upgrade

EXAMPLES_PER_OPERATION = 12


@pytest.fixture(scope="module")
def fuzz_schema(tmp_path_factory):
    from ddfs.app import create_app

    folder = tmp_path_factory.mktemp("fuzz")
    url = f"sqlite:///{folder / 'fuzz.db'}"
    upgrade(make_engine(url))
    app = create_app(Settings(database_url=url, data_dir=folder / "data", job_workers=0, max_upload_mb=1))
    from fastapi.testclient import TestClient

    with TestClient(app) as client:  # something to find: a rig and a dataset
        client.post("/api/v1/rigs/presets/paper")
        client.post("/api/v1/datasets", data={"kind": "friction"}, files={"file": ("f.csv", b"axis,velocity,force\ny1,0.01,40\n")})
    return schemathesis.openapi.from_asgi("/openapi.json", app)


schema = schemathesis.pytest.from_fixture("fuzz_schema")


@schema.parametrize()
@settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_input_gives_a_server_error(case):
    case.call_and_validate(checks=[not_a_server_error])
