"""Docker does not run on the development machines; keep docker-compose.yml honest by reading it."""

from pathlib import Path

import yaml

from ddfs.cli import build_parser
from ddfs.settings import Settings

REPO = Path(__file__).resolve().parents[1]


def _compose():
    return yaml.safe_load((REPO / "docker-compose.yml").read_text())


def test_services_volumes_and_healthchecks():
    c = _compose()
    assert {"db", "api", "worker"} <= set(c["services"])
    db = c["services"]["db"]
    assert db["image"].startswith("postgres:16")
    assert any(v.startswith("pgdata:") for v in db["volumes"]) and "pgdata" in c["volumes"]
    assert "healthcheck" in db and "pg_isready" in " ".join(db["healthcheck"]["test"])
    assert "healthcheck" in c["services"]["api"]
    assert c["services"]["api"]["depends_on"]["db"]["condition"] == "service_healthy"


def test_env_vars_are_real_settings():
    c = _compose()
    fields = {f"DDFS_{name.upper()}" for name in Settings.model_fields}
    for svc in ("api", "worker"):
        env = c["services"][svc]["environment"]
        assert set(env) <= fields, set(env) - fields
        s = Settings(**{k[5:].lower(): v for k, v in env.items()})
        assert s.database_url.startswith("postgresql+psycopg://") and "@db:5432/" in s.database_url


def test_commands_are_real_cli_commands():
    c = _compose()
    sub = build_parser()._subparsers._group_actions[0].choices  # the registered sub-commands
    api_cmd = " ".join(c["services"]["api"]["command"])
    assert "ddfs migrate" in api_cmd and "ddfs serve" in api_cmd
    worker_cmd = c["services"]["worker"]["command"]
    assert worker_cmd[0] == "ddfs" and worker_cmd[1] in sub
    for name in ("serve", "migrate"):
        assert name in sub


def test_dockerfile_copies_what_the_app_needs():
    text = (REPO / "Dockerfile").read_text()
    for part in ("backend", "frontend", "migrations", "pip install"):
        assert part in text
