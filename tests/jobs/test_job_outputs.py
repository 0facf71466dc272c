"""A job's output dataset is stored as data: its channels, the same blobs an upload makes, and no
CSV "original"; its CSV is written from the channels when asked for, block by block, with the
text that the stored CSV had before."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest
from sqlalchemy import select

from ddfs.ingest import measurement_to_csv
from ddfs.jobs.context import JobContext
from ddfs.jobs.registry import kinds
from ddfs.jobs.runner import execute_job
from ddfs.science.rig import RigParameters
from ddfs.science.measurement import Measurement
from ddfs.services import downloads
from ddfs.storage import datasets as dataset_repo
from ddfs.storage.arrays import encode_channel
from ddfs.storage.models import Blob, Dataset
from tests.science.control.rigs import closed_loop_rig

PARAMS = {"controller": "ccsmc", "duration_s": 0.5, "X_g": 0.1, "noise": {"scale_m": 1e-7, "seed": 3}}


def _simulate(client, db) -> tuple[dict, dict]:
    rig = client.post("/api/v1/rigs", json={"name": "closed-loop rig", "parameters": closed_loop_rig().to_dict()}).json()
    r = client.post("/api/v1/jobs", json={"kind": "simulate", "rig_id": rig["id"], "params": PARAMS})
    assert r.status_code == 202, r.text
    execute_job(db[1], r.json()["id"], worker_id="test", heartbeat_s=None)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert job["status"] == "succeeded", job["error"]
    return rig, job


def _same_run(rig: dict, job: dict):
    """The kind's own output for the job's inputs, computed here again (the run is deterministic)."""
    spec = kinds()["simulate"]
    ctx = JobContext(job_id=job["id"], kind="simulate", params=spec.params.model_validate(PARAMS), datasets=[],
                     rig=RigParameters.from_dict(rig["parameters"]), rig_id=rig["id"], rig_revision=1, report=lambda *_: None)
    return spec.run(ctx).datasets[0].measurement


def test_a_simulated_run_is_stored_as_its_channels_with_no_csv_original(client, db, session):
    rig, job = _simulate(client, db)
    (ds_id,) = job["output_dataset_ids"]
    ds = client.get(f"/api/v1/datasets/{ds_id}").json()
    assert ds["sha256"] is None and ds["size"] is None and ds["format"] == "derived"
    measurement = _same_run(rig, job)
    assert [c["name"] for c in ds["channels"]] == measurement.names
    # the blobs an upload of the same arrays makes, and no raw (original file) blob at all
    stored = session.scalars(select(Dataset).where(Dataset.id == ds_id)).one()
    for channel, expected in zip(stored.channels, measurement.channels):
        assert channel.blob_sha256 == encode_channel(expected.values).sha256
    assert session.scalar(select(Blob.sha256).where(Blob.codec == "raw")) is None

    # its CSV, from /csv and from /file, is the text the job used to store as its original
    before = measurement_to_csv(measurement)
    csv = client.get(f"/api/v1/datasets/{ds_id}/csv")
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    assert csv.content == before
    original = client.get(f"/api/v1/datasets/{ds_id}/file")
    assert original.status_code == 200 and original.content == before
    assert f"simulate-job-{job['id']}.csv" in original.headers["content-disposition"]
    # and the page says where it came from instead of offering an original file
    page = client.get(f"/datasets/{ds_id}").text
    assert "no original file" in page and f"/api/v1/datasets/{ds_id}/file" not in page


def test_a_long_record_is_written_as_csv_block_by_block_with_the_same_text(client, session):
    # longer than one read block (two codec frames), with values that test the formatting:
    # NaN (an empty cell), infinities, numbers from 1e-300 to 1e300, negative zero
    n = downloads.CSV_READ_ROWS + 12_345
    rng = np.random.default_rng(7)
    u = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)
    z = rng.normal(size=n)
    z[[3, 70_000, 70_001, n - 1]] = [np.nan, np.inf, -np.inf, -0.0]
    m = Measurement.from_arrays({"time": np.arange(n) * 1e-4, "u1": u, "=z": z}, units={"time": "s", "u1": "V", "=z": "m"})
    ds = dataset_repo.create(session, kind="sweep_sine", name="long", fmt="derived", original_filename="long.csv",
                             original=None, original_sha256=None, measurement=m, meta={"inputs": ["u1"], "outputs": ["=z"]})
    session.commit()
    csv = client.get(f"/api/v1/datasets/{ds.id}/csv")
    assert csv.status_code == 200
    assert csv.content == measurement_to_csv(m)  # the text of the one-piece writer
    back = pd.read_csv(io.BytesIO(csv.content))
    assert list(back.columns) == ["time [s]", "u1 [V]", "'=z [m]"]  # the formula neutralised
    np.testing.assert_array_equal(back["u1 [V]"].to_numpy(), u)
    np.testing.assert_array_equal(back["'=z [m]"].to_numpy(), z)


def test_a_csv_of_channels_of_different_lengths_is_refused_before_it_starts(client, session):
    # a job may store channels of several lengths (a spectrum beside its record): no one table
    m = Measurement.from_arrays({"frequency": np.arange(3.0), "time": np.arange(5.0)}, units={"frequency": "Hz", "time": "s"})
    ds = dataset_repo.create(session, kind="sweep_sine", name="two lengths", fmt="derived", original_filename="x.csv",
                             original=None, original_sha256=None, measurement=m, meta={})
    session.commit()
    for route in ("csv", "file"):
        r = client.get(f"/api/v1/datasets/{ds.id}/{route}")
        assert r.status_code == 409 and "differ in length" in r.json()["detail"], r.text
        assert client.get(f"/api/v1/datasets/999999/{route}").status_code == 404
