"""The demo campaign: the paper rig, a virtual-bench campaign uploaded like a user's files, and
every identification and comparison job on it, so a new user's first page has results.

``run_demo`` is idempotent. Everything it creates is marked: the rig by its name
(:data:`DEMO_RIG_NAME`), datasets by the tag :data:`DEMO_TAG` plus their file stem as name,
jobs by (kind, rig, dataset ids, params). A second run finds them and creates nothing new.

Jobs: ``ddfs demo`` submits them through :func:`ddfs.services.jobs.submit` (queued in the
same transaction, deferred to procrastinate on PostgreSQL) and then, by default, runs each one
itself the way a worker does (:func:`ddfs.jobs.runner.execute_job` with a ``job_factory``):
the kinds prepared once here, each job in a process forked from this one, supervised with its
heartbeat, its time limit and a cancel that ends it. Before, the jobs ran in this process with
no heartbeat but their progress reports, so a running server could take a simulation that
reported none for 20 s (four of its missed heartbeats) for abandoned, and run it again. That is safe beside a running ``ddfs serve``
or ``ddfs worker``: a job is claimed atomically, so whoever comes second gets "skipped" or
"busy" and does nothing. Running them here means the dashboard is populated when the command
returns, whether or not a server is up; ``run_jobs=False`` only queues them (the serving
process or the workers then run them). ``model_update`` needs the modal results, so it is
submitted after the other jobs have run, with the measured modes of every configuration as
its targets; with ``run_jobs=False`` it is left out and the summary says so.

Files are written under ``<DDFS_DATA_DIR>/demo/``, each with ``<stem>.truth.json`` beside it.
The closed-loop runs (pitch_error, sync_error: simulated on the truth rig) are compared with the
model by ``sync_compare`` and ``pitch_study``, and ``controller_compare`` simulates Table 7.

The campaign is generated from a hidden truth, the preset as built
(:mod:`ddfs.science.virtual_bench.built_machine`: unequal screws, other guide stiffnesses,
asymmetric friction, workpiece inertia growing with Z_g), written to ``truth_rig.json``; a
``modal_compare`` job then shows the model missing the bench, and the error of its predictions
at the raised configurations after updating at Z_g = 0.
"""

from __future__ import annotations

import json
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from ddfs.ingest.writers import write_measurement
from ddfs.jobs.kinds.modal_extract import measured_modes
from ddfs.jobs.registry import kinds, prepare_kinds
from ddfs.jobs.runner import execute_job, job_sessions
from ddfs.science.comparison.modal import MeasuredMode, merge_modes
from ddfs.science.rig import RigParameters
from ddfs.science.virtual_bench import BenchRecord, CampaignPlan, campaign
from ddfs.science.virtual_bench.built_machine import built_machine
from ddfs.science.virtual_bench.record import jsonable
from ddfs.services import uploads
from ddfs.services import jobs as job_service
from ddfs.services import rigs as rig_service
from ddfs.settings import Settings
from ddfs.storage import datasets as dataset_repo
from ddfs.storage import jobs as job_repo
from ddfs.storage import rigs as rig_repo
from ddfs.storage.database import session_scope

__all__ = ["DEMO_TAG", "DEMO_RIG_NAME", "DEMO_SEED", "FORMAT_OF_KIND", "DemoSummary", "run_demo", "jobs_for", "closed_loop_jobs"]

DEMO_TAG = "demo"
DEMO_RIG_NAME = "Paper rig (demo)"
DEMO_SEED = 20240601
#: File format each kind is written in, so the demo exercises every importer.
FORMAT_OF_KIND = {"hammer": "uff", "sweep_sine": "tdms", "friction": "csv", "accel_run": "csv",
                  "pitch_error": "csv", "sync_error": "tdms"}
#: Hammer blocks and modal band used by the demo's jobs (modal_extract and modal_compare). The band
#: holds the rig's four elastic modes at every configuration the demo tests (37-448 Hz; the fifth is
#: the rigid-body mode at 0 Hz): at 450 Hz it ended inside the 447.6 Hz mode at Z_g 300 mm,
#: X_g 400 mm, which neither hit then reported.
HAMMER_BLOCK_S = 1.0
MODAL_BAND_HZ = (20.0, 500.0)
_SAME_MODE_RTOL = 0.01


@dataclass
class DemoSummary:
    """What a demo run did: ids created or found, and counts."""

    rig_id: int
    directory: str
    datasets_created: int = 0
    datasets_found: int = 0
    jobs_created: int = 0
    jobs_found: int = 0
    job_status: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    def job(self, found: tuple[int, bool]) -> int:
        """Count a job of :func:`_find_or_submit` (``(id, new)``) as created or found; its id."""
        job_id, new = found
        self.jobs_created += new
        self.jobs_found += not new
        return job_id


def _demo_rig(session: Session, settings: Settings) -> tuple[int, bool]:
    rig = rig_repo.get_by_name(session, DEMO_RIG_NAME)
    if rig is not None:
        return rig.id, False
    return rig_service.create_paper_preset(session=session, name=DEMO_RIG_NAME, computed_dir=settings.computed_dir).id, True


def _existing_dataset(session: Session, rig_id: int, name: str) -> int | None:
    return dataset_repo.id_tagged(session, rig_id=rig_id, name=name, tag=DEMO_TAG)


def _write(record: BenchRecord, directory: Path) -> Path:
    fmt = FORMAT_OF_KIND[record.kind]
    path = directory / f"{record.name}.{fmt}"
    write_measurement(record.measurement, path, fmt)
    (directory / f"{record.name}.truth.json").write_text(json.dumps(jsonable(record.to_dict()), indent=1))
    return path


def jobs_for(kind: str, meta: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """(job kind, params) the demo runs on one dataset of ``kind``."""
    lo, hi = MODAL_BAND_HZ
    if kind == "hammer":
        frf = {"block_length_s": HAMMER_BLOCK_S}
        return [("frf_estimate", frf), ("modal_extract", {"f_min": lo, "f_max": hi, "frf": frf})]
    if kind == "sweep_sine":
        acc = [c for c in meta.get("outputs", []) if c.startswith("acc_")]
        return [("frf_estimate", {"segment_s": 1.0}),
                ("modal_extract", {"f_min": lo, "f_max": hi, "frf": {"segment_s": 1.0, "outputs": acc}})]
    if kind == "friction":
        return [("friction_fit", {})]
    if kind == "accel_run":
        return [("mass_identify", {})]
    return []


def closed_loop_jobs(uploaded: list[tuple[int, BenchRecord]]) -> list[tuple[str, dict[str, Any], list[int]]]:
    """(job kind, params, dataset ids) of the closed-loop comparisons over the whole campaign."""
    sync = [i for i, r in uploaded if r.kind == "sync_error"]
    pitch = [(i, r) for i, r in uploaded if r.kind == "pitch_error"]
    jobs: list[tuple[str, dict[str, Any], list[int]]] = [("controller_compare", {}, [])]
    if sync:
        jobs.append(("sync_compare", {}, sync))
    if pitch:
        grid = {"X_g_values": sorted({float(r.meta["X_g"]) for _, r in pitch}),
                "Z_g_values": sorted({float(r.meta["Z_g"]) for _, r in pitch})}
        jobs.append(("pitch_study", grid, [i for i, _ in pitch]))
    return jobs


def _find_or_submit(session: Session, *, kind: str, rig_id: int, dataset_ids: list[int], params: dict[str, Any],
                    backend: str) -> tuple[int, bool]:

    clean = kinds()[kind].params.model_validate(params).model_dump(mode="json")
    existing = job_repo.id_of_same(session, kind=kind, rig_id=rig_id, dataset_ids=dataset_ids, params=clean)
    if existing is not None:
        return existing, False
    job = job_service.submit(session=session, kind=kind, rig_id=rig_id, dataset_ids=dataset_ids, params=params, backend=backend)
    return job.id, True


def _run(factory: sessionmaker[Session], settings: Settings, job_ids: list[int], say: Callable[[str], None]) -> dict[int, str]:
    """Run the jobs one after the other as a worker does: each in a process forked from this one
    (the kinds prepared here first), with its heartbeat, its time limit and a cancel that ends it."""
    prepare_kinds()  # once per process: a no-op after the first call's work is done

    job_factory = job_sessions(settings.database_url, busy_timeout_s=settings.sqlite_busy_timeout_s)
    out = {}
    for k, jid in enumerate(job_ids):
        outcome = execute_job(factory, jid, worker_id=f"{socket.gethostname()}:{os.getpid()}:demo", heartbeat_s=settings.heartbeat_s,
                              job_factory=job_factory)
        with session_scope(factory) as s:  # a read: on SQLite a write scope would take the write lock
            job = job_repo.get(s, jid)
            out[jid] = job.status
            say(f"  job {k + 1}/{len(job_ids)}: {job.kind} #{jid} {job.status}"
                + ("" if outcome.status in ("succeeded", "skipped") else f" ({outcome.status})")
                + (f": {job.error}" if job.status == "failed" else ""))
    return out


def _targets(factory: sessionmaker[Session], modal_jobs: list[tuple[int, float, float, dict[str, str]]]) -> list[dict[str, Any]]:
    """Measured modes per configuration, merged over the y- and z-hit extractions (a y hit does
    not see the pitch modes at Z_g = 0, a z hit sees little else), each with its corner shape
    (real part of the shape normalised to its largest component), so that model updating pairs
    modes by MAC: a mode that one hit direction barely excites (at Z_g = 0 a y hit does not see
    pitch) is then not paired with its neighbour in frequency, as pairing by order would do."""
    per_config: dict[tuple[float, float], list[MeasuredMode]] = {}
    with session_scope(factory) as s:  # a read: on SQLite a write scope would take the write lock
        for jid, z, x, dofs in modal_jobs:
            job = job_repo.get(s, jid)
            if job is None or job.status != "succeeded":
                continue
            # merged across extractions only, by modal_compare's rule: a close pair one extraction
            # told apart stays two modes
            modes = [MeasuredMode(float(m["frequency_hz"]),
                                  {dofs[ch]: float(v[0]) for ch, v in (m.get("shape") or {}).items() if ch in dofs} or None)
                     for m in measured_modes(job.result)]
            per_config[(z, x)] = merge_modes(per_config.get((z, x), []), modes, _SAME_MODE_RTOL)
    out = []
    for (z, x), found in sorted(per_config.items()):
        if found:
            with_shapes = all(m.shape for m in found)  # MAC pairing needs every mode's shape
            out.append({"Z_g": z, "X_g": x, "label": f"demo Z_g={z:g} m X_g={x:g} m",
                        "modes": [{"frequency_hz": m.frequency_hz, **({"shape": dict(m.shape)} if with_shapes else {})}
                                  for m in sorted(found, key=lambda m: m.frequency_hz)]})
    return out


def _modal_compare(factory: sessionmaker[Session], rig_id: int, modal_jobs: list[tuple[int, float, float, dict[str, str]]],
                   backend: str, summary: DemoSummary) -> int | None:
    """The campaign against both models, updated on the Z_g = 0 configurations and judged at the
    raised ones (the prediction the model never saw), from the hammer records whose modal_extract
    succeeded: given the records (not the extract results), the job also draws each
    configuration's measured FRF over the models'."""
    with session_scope(factory, write=True) as s:
        done = {jid: job for jid, *_ in modal_jobs if (job := job_repo.get(s, jid)) is not None and job.status == "succeeded"}
        if not done:
            return None
        records = sorted({ds for job in done.values() for ds in job.dataset_ids})
        fit_on = sorted({(z, x) for jid, z, x, _ in modal_jobs if jid in done and z == 0.0})
        # the records extracted as the demo's own modal_extract jobs extract them (band and blocks),
        # so that the comparison's measured modes are those the job pages show
        (_, _), (_, extract) = jobs_for("hammer", {})
        params = {"fit_on": [{"Z_g": z, "X_g": x} for z, x in fit_on], "n_starts": 4, "extract": extract}
        jid = summary.job(_find_or_submit(s, kind="modal_compare", rig_id=rig_id, dataset_ids=records, params=params, backend=backend))
    return jid


def run_demo(*, settings: Settings, factory: sessionmaker[Session], run_jobs: bool = True, seed: int = DEMO_SEED,
             plan: CampaignPlan | None = None, z_values=None, say: Callable[[str], None] = print) -> DemoSummary:
    """Create (or find) the demo rig, campaign datasets and jobs; run the jobs unless ``run_jobs`` is False.

    Parameters
    ----------
    settings : Settings
        ``data_dir`` receives ``demo/``; upload limits and job backend come from here.
    factory : sessionmaker
        Sessions on the migrated database.
    seed : int
        Seed of the campaign's random numbers (the same seed gives the same files).
    plan : CampaignPlan, optional
        Record sizes; default :meth:`CampaignPlan.demo`.
    z_values : sequence of float, optional
        Centre-of-gravity heights (m), default 0, 0.15, 0.30.
    say : callable
        Progress lines go here.
    """
    started = time.monotonic()
    backend = settings.effective_job_backend
    directory = Path(settings.data_dir) / "demo"
    directory.mkdir(parents=True, exist_ok=True)
    with session_scope(factory, write=True) as s:
        rig_id, created = _demo_rig(s, settings)
        # The campaign's truth comes from the rig's first revision, the preset as the demo made
        # it: a revision applied since (a model update the user took) must not change the files
        # and truth a rerun writes beside the datasets the first run stored.
        params = RigParameters.from_dict(rig_service.parameters_of(session=s, rig_id=rig_id, revision=1)[0].to_dict())
    summary = DemoSummary(rig_id=rig_id, directory=str(directory))
    say(f"demo rig #{rig_id} ({'created' if created else 'found'}): {DEMO_RIG_NAME}")

    kwargs = {} if z_values is None else {"z_values": tuple(z_values)}
    # The campaign comes from a hidden "truth" that differs from the preset the way a built
    # machine differs from its model (virtual_bench.built_machine), so the comparisons show
    # a real discrepancy; truth_rig.json beside the files says what it is.
    truth = built_machine(params)
    (directory / "truth_rig.json").write_text(json.dumps(jsonable(truth.to_dict()), indent=1))
    records = list(campaign(truth.built, np.random.default_rng(seed), plan=plan or CampaignPlan.demo(), rig_at=truth.at, **kwargs))
    say(f"generated {len(records)} virtual-bench records in {time.monotonic() - started:.1f} s")
    uploaded = _store_records(factory, settings, rig_id, records, directory, summary, say)
    job_ids, modal_jobs = _submit_jobs(factory, rig_id, uploaded, backend, summary)
    say(f"{summary.jobs_created} job(s) submitted, {summary.jobs_found} found from an earlier run")

    if run_jobs:
        _run_jobs(factory, settings, rig_id, job_ids, modal_jobs, backend, summary, say)
    else:
        summary.notes.append("jobs queued only; model_update is submitted by a run that executes the jobs (it needs their modes)")
    summary.elapsed_s = time.monotonic() - started
    say(f"demo done in {summary.elapsed_s:.1f} s: {summary.datasets_created} dataset(s) uploaded, {summary.datasets_found} found; "
        f"jobs {json.dumps(summary.job_status) if summary.job_status else 'queued'}")
    return summary


def _store_records(factory: sessionmaker[Session], settings: Settings, rig_id: int, records: list[BenchRecord], directory: Path,
                   summary: DemoSummary, say: Callable[[str], None]) -> list[tuple[int, BenchRecord]]:
    """Each record written as a file in ``directory`` and stored as a dataset of the rig,
    unless a dataset of its name is there already; ``(dataset id, record)`` of each."""
    uploaded: list[tuple[int, BenchRecord]] = []
    for k, record in enumerate(records):
        path = _write(record, directory)
        with session_scope(factory) as s:
            found = _existing_dataset(s, rig_id, record.name)
        if found is None:
            # as `ddfs import` stores a file: parsed with no transaction open, so a server
            # sharing the database is not held up by the demo's parses (in this process: the
            # files are the demo's own, not a stranger's)
            ds, existing = uploads.import_file(
                factory=factory, path=path, kind=record.kind, tmp_dir=Path(settings.data_dir) / "tmp",
                max_bytes=settings.max_upload_bytes, rig_id=rig_id, name=record.name,
                tags=[DEMO_TAG, f"demo:{record.kind}"], meta=jsonable(record.meta))
            found = ds.id if ds is not None else existing
            summary.datasets_created += ds is not None
            summary.datasets_found += ds is None
            state = "uploaded" if ds is not None else "exists"
        else:
            summary.datasets_found += 1
            state = "exists"
        uploaded.append((found, record))
        say(f"[{k + 1}/{len(records)}] {state:8s} {path.name} -> dataset {found}")
    return uploaded


def _submit_jobs(factory: sessionmaker[Session], rig_id: int, uploaded: list[tuple[int, BenchRecord]], backend: str,
                 summary: DemoSummary) -> tuple[list[int], list[tuple[int, float, float, dict[str, str]]]]:
    """The jobs of each stored record, the model's modes at every tested configuration and the
    closed-loop comparisons, submitted unless found; their ids, and each hammer record's
    modal_extract job with its (Z_g, X_g) and response DOFs."""
    job_ids: list[int] = []
    modal_jobs: list[tuple[int, float, float, dict[str, str]]] = []
    with session_scope(factory, write=True) as s:
        for ds_id, record in uploaded:
            for kind, p in jobs_for(record.kind, record.meta):
                jid = summary.job(_find_or_submit(s, kind=kind, rig_id=rig_id, dataset_ids=[ds_id], params=p, backend=backend))
                job_ids.append(jid)
                if kind == "modal_extract" and record.kind == "hammer":
                    modal_jobs.append((jid, float(record.meta["Z_g"]), float(record.meta["X_g"]), dict(record.meta["response_dofs"])))
        configs = sorted({(float(r.meta["Z_g"]), float(r.meta["X_g"])) for _, r in uploaded if r.kind == "hammer"})
        for z, x in configs:  # the model's modes at every tested configuration, to compare with
            job_ids.append(summary.job(_find_or_submit(s, kind="modal_analysis", rig_id=rig_id, dataset_ids=[],
                                                       params={"Z_g": z, "X_g": x}, backend=backend)))
        for kind, p, ids in closed_loop_jobs(uploaded):
            job_ids.append(summary.job(_find_or_submit(s, kind=kind, rig_id=rig_id, dataset_ids=ids, params=p, backend=backend)))
    return job_ids, modal_jobs


def _run_jobs(factory: sessionmaker[Session], settings: Settings, rig_id: int, job_ids: list[int], modal_jobs: list[tuple[int, float, float, dict[str, str]]],
              backend: str, summary: DemoSummary, say: Callable[[str], None]) -> None:
    """Run the submitted jobs, then model_update on the modes they found and modal_compare;
    the jobs' final states counted in ``summary.job_status``."""
    status = _run(factory, settings, job_ids, say)
    targets = _targets(factory, modal_jobs)
    if targets:
        with session_scope(factory, write=True) as s:
            jid = summary.job(_find_or_submit(s, kind="model_update", rig_id=rig_id, dataset_ids=[],
                                              params={"targets": targets, "n_starts": 4}, backend=backend))
        status.update(_run(factory, settings, [jid], say))
    compare = _modal_compare(factory, rig_id, modal_jobs, backend, summary)
    if compare is not None:
        status.update(_run(factory, settings, [compare], say))
    for st in status.values():
        summary.job_status[st] = summary.job_status.get(st, 0) + 1
