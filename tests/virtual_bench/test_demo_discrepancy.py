"""The demo's campaign comes from a hidden built machine, not the preset: its modal comparison
shows the model missing the bench, the update at Z_g = 0 closing the gap there, and the error
of the predictions at the raised configurations."""

from __future__ import annotations

import json

from sqlalchemy import select

from ddfs.science.virtual_bench import CampaignPlan
from ddfs.science.virtual_bench.built_machine import STIFFNESS_FACTORS
from ddfs.services.demo import run_demo
from ddfs.settings import Settings
from ddfs.storage.database import make_engine, make_session_factory, session_scope
from ddfs.storage.migrate import upgrade
from ddfs.storage.models import Job
from tests.tolerances import MODAL_HAMMER_FREQUENCY_RTOL

_PLAN = CampaignPlan(sweep_duration_s=4.0, sync_duration_s=0.5)


def test_demo_comparison_shows_the_discrepancy_and_the_held_out_error(tmp_path):
    settings = Settings(database_url=f"sqlite:///{tmp_path}/demo.db", data_dir=tmp_path / "data", job_workers=0)
    engine = make_engine(settings.database_url)
    upgrade(engine)
    factory = make_session_factory(engine)
    summary = run_demo(settings=settings, factory=factory, plan=_PLAN, z_values=(0.0, 0.3), say=lambda line: None)
    assert summary.job_status == {"succeeded": sum(summary.job_status.values())}
    truth = json.loads((tmp_path / "data" / "demo" / "truth_rig.json").read_text())
    assert truth["stiffness_factors"] == STIFFNESS_FACTORS
    assert truth["built"]["k_e1"] != truth["nominal"]["k_e1"]
    with session_scope(factory) as s:
        job = s.scalars(select(Job).where(Job.kind == "modal_compare")).one()
        result = job.result
    paper = next(x for x in result["summary"] if x["model"] == "paper")
    assert paper["n"] >= 3 * 6 and paper["max_error"] > 0.05  # the preset misses the built machine by several per cent
    assert paper["max_error"] < 0.5  # ... by per cent, not by a mode paired with a look-alike a factor 3 away
    # the job was given the hammer records: one measured FRF over the models' per configuration
    assert {(o["Z_g"], o["X_g"]) for o in result["frf_overlays"]} == {(c["Z_g"], c["X_g"]) for c in result["configurations"]}
    pred = {(x["stage"], x["fitted"]): x for x in result["prediction"]["summary"]}
    # updating at Z_g = 0 closes the gap there (down to the identification error) ...
    assert pred[("after", True)]["max_error"] < 2 * MODAL_HAMMER_FREQUENCY_RTOL < pred[("before", True)]["max_error"]
    # ... and at 300 mm, which the update never saw, the workpiece inertia the 5-DOF model
    # cannot follow leaves an error larger than the fitted one
    assert pred[("after", False)]["max_error"] > 2 * pred[("after", True)]["max_error"]
    assert pred[("after", False)]["max_error"] < pred[("before", False)]["max_error"]
    assert {(c["Z_g"], c["X_g"]) for c in result["prediction"]["fit_on"]} == {(0.0, x) for x in (0.0, 0.2, 0.4)}
