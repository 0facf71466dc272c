"""The rig page's natural frequencies against Z_g and X_g: both models' MAC-tracked sweeps, one
group per fixed value of the other coordinate (every measured X_g on the Z_g sweep, every
measured Z_g on the X_g sweep, and the rig's own), with the rig's measured modes.

Measured modes come from the rig's ``modal_table`` datasets (their Z_g/X_g columns, else their
meta) and from its succeeded ``modal_extract`` jobs (the configuration their result records).
A point without a configuration takes the rig's value, and the answer says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from sqlalchemy.orm import Session

from ddfs.jobs.kinds.modal_extract import measured_modes
from ddfs.science.comparison import CONFIGURATION_TOL_M, same_configuration
from ddfs.science.dynamics import SweepResult, sweep
from ddfs.science.rig import RigParameters
from ddfs.services import rigs as rig_service
from ddfs.storage import datasets as dataset_repo
from ddfs.storage import jobs as job_repo

__all__ = ["MeasuredPoint", "SweepGroup", "RigSweeps", "rig_sweeps", "SWEEP_POINTS", "Z_G_RANGE_M", "X_G_SHARE"]

#: Points per sweep: 2 mm steps over the 300 mm of Z_g, smooth at the page's width.
SWEEP_POINTS = 151
#: The paper's workpiece heights (Figs. 10-12), widened to any measured Z_g.
Z_G_RANGE_M = (0.0, 0.3)
#: X_g is swept over +/- this share of L (|X_g| <= L/2 is the model's limit), widened to any measured X_g.
X_G_SHARE = 0.4
#: Groups per figure at most (the most measured first, then the rig's own value): beyond that
#: a legend is unreadable; the page says which were left out.
MAX_GROUPS = 6
#: Sources read per kind: a campaign of a few hundred runs fits.
MAX_SOURCES = 1000
#: Two modes of one configuration within this relative distance are one measured mode (a y and
#: a z impact find the same mode).
SAME_MODE_RTOL = 0.01
MODELS = ("paper", "two_dof")


@dataclass(frozen=True)
class MeasuredPoint:
    Z_g: float
    X_g: float
    frequency_hz: float
    sources: tuple[str, ...]


@dataclass(frozen=True)
class SweepGroup:
    """Both models' sweep along ``axis`` with ``other`` fixed at ``fixed`` (m), and the measured
    points at that fixed value."""

    axis: str
    other: str
    fixed: float
    sweeps: dict[str, SweepResult]
    measured: list[MeasuredPoint]
    is_rig_value: bool


@dataclass
class RigSweeps:
    rig_id: int
    revision: int
    params: RigParameters
    groups: list[SweepGroup]
    n_measured: int
    notes: list[str] = field(default_factory=list)


def _add(points: list[dict], z: float, x: float, f: float, source: str) -> None:
    if not np.isfinite(f) or f <= 0:
        return
    for p in points:
        if same_configuration((p["Z_g"], p["X_g"]), (z, x)) and abs(p["frequency_hz"] - f) <= SAME_MODE_RTOL * p["frequency_hz"]:
            if source not in p["sources"]:
                p["sources"].append(source)
            return
    points.append({"Z_g": z, "X_g": x, "frequency_hz": f, "sources": [source]})


def measured_points(*, session: Session, rig_id: int, params: RigParameters, notes: list[str]) -> list[MeasuredPoint]:
    """The rig's measured natural frequencies with their configuration (m, Hz)."""
    points: list[dict] = []
    guessed = set()
    tables, _ = dataset_repo.list_page(session, dataset_repo.DatasetFilter(kind="modal_table", rig_id=rig_id),
                                       limit=MAX_SOURCES, offset=0)
    for ds in tables:
        ch = dataset_repo.load_channels(session, ds, [c.name for c in ds.channels if c.name in ("frequency", "Z_g", "X_g")])
        if "frequency" not in ch:
            continue
        n = ch["frequency"].size
        cols = []
        for key in ("Z_g", "X_g"):
            if key in ch:
                cols.append(ch[key])
                continue
            value = (ds.meta or {}).get(key)
            if value is None:
                value = getattr(params, key)
                guessed.add(f"dataset {ds.id}")
            cols.append(np.full(n, float(value)))
        for f, z, x in zip(ch["frequency"], *cols):
            _add(points, float(z), float(x), float(f), f"dataset {ds.id}")
    jobs, _ = job_repo.list_page(session, job_repo.JobFilter(kind="modal_extract", rig_id=rig_id, status="succeeded"),
                                 limit=MAX_SOURCES, offset=0)
    for job in sorted(jobs, key=lambda j: j.id):
        result = job.result or {}
        cfg = []
        for key in ("Z_g", "X_g"):
            value = result.get(key)
            if value is None:
                value = getattr(params, key)
                guessed.add(f"job {job.id}")
            cfg.append(float(value))
        for mode in measured_modes(result):
            _add(points, cfg[0], cfg[1], float(mode["frequency_hz"]), f"job {job.id}")
    if guessed:
        notes.append(f"{', '.join(sorted(guessed))} record no Z_g/X_g: drawn at the rig's configuration")
    return [MeasuredPoint(p["Z_g"], p["X_g"], p["frequency_hz"], tuple(p["sources"])) for p in points]


def _values(points: list[MeasuredPoint], key: str, own: float) -> list[tuple[float, bool]]:
    """Fixed values of ``key`` to draw groups at: the measured ones (most points first) and the rig's own."""
    counts: dict[float, int] = {}
    for p in points:
        v = getattr(p, key)
        match = next((k for k in counts if abs(k - v) <= CONFIGURATION_TOL_M), v)
        counts[match] = counts.get(match, 0) + 1
    chosen = sorted(counts, key=lambda v: -counts[v])[:MAX_GROUPS - 1]
    if not any(abs(v - own) <= CONFIGURATION_TOL_M for v in chosen):
        chosen.append(own)
    return [(v, abs(v - own) <= CONFIGURATION_TOL_M) for v in sorted(chosen)]


def rig_sweeps(*, session: Session, rig_id: int, revision: int | None = None) -> RigSweeps:
    """Both sweeps of the rig page. Raises NotFound for an unknown rig or revision."""
    params, number = rig_service.parameters_of(session=session, rig_id=rig_id, revision=revision)
    notes: list[str] = []
    points = measured_points(session=session, rig_id=rig_id, params=params, notes=notes)
    zs = [p.Z_g for p in points] + list(Z_G_RANGE_M)
    half = params.L / 2
    xs = [min(max(p.X_g, -half), half) for p in points] + [-X_G_SHARE * params.L, X_G_SHARE * params.L]
    spans = {"Z_g": np.linspace(min(zs), max(zs), SWEEP_POINTS), "X_g": np.linspace(min(xs), max(xs), SWEEP_POINTS)}
    groups: list[SweepGroup] = []
    for axis, other in (("Z_g", "X_g"), ("X_g", "Z_g")):
        values = _values(points, other, getattr(params, other))
        n_measured_values = len({round(getattr(p, other) / CONFIGURATION_TOL_M) for p in points})
        if n_measured_values > MAX_GROUPS - 1:
            notes.append(f"the {axis} figure draws {MAX_GROUPS - 1} of the {n_measured_values} measured {other} values "
                         "(those with the most points)")
        for fixed, own in values:
            at = params.with_changes(**{other: float(fixed)})
            groups.append(SweepGroup(axis=axis, other=other, fixed=float(fixed),
                                     sweeps={m: sweep(at, {axis: spans[axis]}, model=m) for m in MODELS},
                                     measured=[p for p in points if abs(getattr(p, other) - fixed) <= CONFIGURATION_TOL_M], is_rig_value=own))
    return RigSweeps(rig_id=rig_id, revision=number, params=params, groups=groups, n_measured=len(points), notes=notes)
