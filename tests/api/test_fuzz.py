"""Property-based fuzzing of every documented endpoint from the OpenAPI schema (schemathesis),
in process against the ASGI app on a migrated SQLite file: whatever the input, never a 500.
Bounded: a fixed number of examples per operation, no network.

The operations are walked with schemathesis' Python API and hypothesis directly rather than
its pytest plugin, which lags behind pytest releases."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error

from ddfs.settings import Settings
from ddfs.storage.database import make_engine
from ddfs.storage.migrate import upgrade
from tests.conftest import TEST_HOSTS

EXAMPLES_PER_OPERATION = 40  # random runs of 40 found the last 500 (an offset past int64)


@pytest.fixture(scope="module")
def fuzz_schema(tmp_path_factory):
    from fastapi.testclient import TestClient

    from ddfs.app import create_app

    folder = tmp_path_factory.mktemp("fuzz")
    url = f"sqlite:///{folder / 'fuzz.db'}"
    upgrade(make_engine(url))
    app = create_app(Settings(database_url=url, data_dir=folder / "data", job_workers=0, max_upload_mb=1, allowed_hosts=TEST_HOSTS))
    with TestClient(app) as client:  # something for the generated requests to find
        client.post("/api/v1/rigs/presets/paper")
        client.post("/api/v1/datasets", data={"kind": "friction"}, files={"file": ("f.csv", b"axis,velocity,force\ny1,0.01,40\n")})
    return schemathesis.openapi.from_asgi("/openapi.json", app)


def test_no_input_gives_a_server_error(fuzz_schema):
    operations = [result.ok() for result in fuzz_schema.get_all_operations()]
    assert len(operations) >= 25  # every endpoint of the API is documented and walked
    for operation in operations:

        @given(operation.as_strategy())
        @settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, suppress_health_check=list(HealthCheck), database=None,
                  derandomize=True)  # the same examples every run: CI never fails by chance
        def check(case):
            case.call_and_validate(checks=[not_a_server_error])

        check()
