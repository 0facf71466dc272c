"""Every job kind is one declaration: parameters, a result model, views. The runner holds kinds
to their result model, and every result the demo stores validates and draws."""

from __future__ import annotations

import pytest
from sqlalchemy import select

from ddfs.jobs.registry import kinds
from ddfs.jobs.results import Result
from ddfs.jobs.runner import execute_job
from ddfs.pages.figures import ViewJob, view_module, views_of
from ddfs.science.virtual_bench import CampaignPlan
from ddfs.services.demo import run_demo
from ddfs.settings import Settings
from ddfs.storage.database import make_engine, make_session_factory, session_scope
from ddfs.storage.migrate import upgrade
from ddfs.storage.models import Job
from tests.jobs import fault_kinds

BUILT_IN = {"frf_estimate", "friction_fit", "mass_identify", "modal_analysis", "modal_compare", "modal_extract", "model_update",
            "simulate", "sync_compare", "pitch_study", "controller_compare", "controller_tune"}


def _quantities(schema: dict) -> dict[str, str]:
    """Field name -> unit over a JSON Schema and its $defs."""
    out = {}
    for part in [schema, *schema.get("$defs", {}).values()]:
        for name, prop in part.get("properties", {}).items():
            if "unit" in prop:
                out[f"{part.get('title')}.{name}"] = prop["unit"]
    return out


@pytest.mark.parametrize("name", sorted(BUILT_IN))
def test_every_kind_declares_a_result_model_and_views_that_resolve(name):
    spec = kinds()[name]
    assert issubclass(spec.result, Result) and spec.views
    for view in spec.views:
        assert callable(view_module(view).build)


def test_the_kinds_endpoint_publishes_result_schemas_with_units(client):
    body = {k["name"]: k for k in client.get("/api/v1/jobs/kinds").json()}
    assert set(body) == BUILT_IN  # and no kind another test registered (tests/jobs/fault_kinds.py)
    modal = _quantities(body["modal_analysis"]["result_schema"])
    assert modal["ModeOut.frequency_hz"] == "Hz" and modal["Table3Row.model_hz"] == "Hz"
    friction = _quantities(body["friction_fit"]["result_schema"])
    assert friction["FrictionSide.v_s"] == "m/s" and friction["FrictionSide.F_v"] == "N s/m"
    assert body["modal_extract"]["params_schema"]["properties"]["f_max"]["unit"] == "Hz"
    assert body["frf_estimate"]["params_schema"]["properties"]["segment_s"]["unit"] == "s"
    # The OpenAPI document types the job per kind.
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    assert {"JobOut_friction_fit", "FrictionFitResult", "Views"} <= set(schemas)


def test_the_fault_kinds_are_registered_for_one_block_only(client):
    names = {kind.name for kind in fault_kinds.FAULT_KINDS}
    with fault_kinds.registered():
        assert names <= {k["name"] for k in client.get("/api/v1/jobs/kinds").json()}
    assert not names & {k["name"] for k in client.get("/api/v1/jobs/kinds").json()} and not names & set(kinds())


def test_a_result_that_does_not_match_its_model_fails_the_job_and_is_not_stored(test_kinds, client, db):
    job = client.post("/api/v1/jobs", json={"kind": "test_bad_result"}).json()
    assert execute_job(db[1], job["id"], worker_id="t", heartbeat_s=None).status == "failed"
    body = client.get(f"/api/v1/jobs/{job['id']}").json()
    assert body["status"] == "failed" and body["result"] is None and body["result_unchecked"] is None
    assert "does not match its model SlowResult" in body["error"] and "slept_s" in body["error"] and "surprise" in body["error"]
    assert client.get(f"/api/v1/jobs/{job['id']}/figures").status_code == 409


def test_every_stored_result_of_the_demo_validates_and_draws(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path}/demo.db", data_dir=tmp_path / "data", job_workers=0)
    engine = make_engine(settings.database_url)
    upgrade(engine)
    factory = make_session_factory(engine)
    run_demo(settings=settings, factory=factory, plan=CampaignPlan(sweep_duration_s=4.0, sync_duration_s=0.5), z_values=(0.15,),
             say=lambda line: None)
    seen = set()
    with session_scope(factory) as s:
        for job in s.scalars(select(Job)):
            assert job.status == "succeeded", (job.kind, job.error)
            spec = kinds()[job.kind]
            result = spec.result.model_validate(job.result)
            views = views_of(spec, ViewJob(id=job.id, kind=job.kind, params=job.params, result=result, rig_id=job.rig_id,
                                           dataset_ids=tuple(job.dataset_ids), output_dataset_ids=tuple(job.output_dataset_ids or ())))
            assert views.figures or views.tables, job.kind
            seen.add(job.kind)
    engine.dispose()
    assert BUILT_IN - {"modal_compare", "simulate", "controller_tune"} <= seen  # the demo runs every kind but these three
