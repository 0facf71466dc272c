"""A dataset's channel values as ``GET /datasets/{id}/data`` and the views read them (stored or
derived): over a range of samples or of an abscissa, min/max-decimated to a number of points
(from the stored overviews where they suffice), or every sample."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from sqlalchemy.orm import Session

from ddfs.science.decimation import Decimated, decimate, from_overview, minmax_indices, overview_may_serve
from ddfs.services.datasets import with_channels
from ddfs.services.derived_channels import derived_for
from ddfs.services.errors import Invalid
from ddfs.storage import datasets as repo
from ddfs.storage.models import Dataset

MAX_POINTS_DEFAULT = 10_000
MAX_POINTS_LIMIT = 1_000_000
#: ``max_points=0``: every sample of the range, not decimated.
FULL_RESOLUTION = 0
#: Values a full-resolution JSON answer may hold (channels x samples): 4 M values are ~80 MB
#: of JSON; a longer record goes out as Parquet or Arrow (GET /datasets/{id}/parquet).
FULL_RESOLUTION_LIMIT = 4_000_000


def _json_floats(values: np.ndarray) -> list[float | None]:
    """JSON has no NaN/Inf: send them as null."""
    out = values.astype(float).tolist()
    if not np.isfinite(values).all():
        out = [v if np.isfinite(v) else None for v in out]
    return out


def _channel_names(values: Sequence[str], known: Sequence[str]) -> list[str]:
    """Each value is a channel name, or (for scripts) several joined by commas; a name that
    itself holds a comma ("force, N") is taken whole."""
    names: list[str] = []
    for value in values:
        if value in known:
            names.append(value)
        else:
            names.extend(part.strip() for part in value.split(",") if part.strip())
    return names


def series(*, session: Session, ds: Dataset, names: Sequence[str], start: int, stop: int, max_points: int) -> dict[str, Decimated]:
    """The named channels (stored or derived) over ``[start, stop)``, min/max-decimated to
    ``max_points`` each: read from a channel's stored overview when one of its levels is fine
    enough (a whole record or a coarse zoom), else from the decoded raw samples."""
    derived = derived_for(ds.kind, {c.name for c in ds.channels})
    stored = [n for n in names if n not in derived]
    out: dict[str, Decimated] = {}
    for name, overview in (repo.load_overviews(session, ds, stored) if overview_may_serve(start, stop, max_points) else {}).items():
        picked = from_overview(overview, start, stop, max_points)
        if picked is not None:
            out[name] = picked
    rest = [n for n in names if n not in out]
    raw = list(dict.fromkeys([n for n in rest if n not in derived] + [s for n in rest if n in derived for s in derived[n].sources]))
    # only the samples of the range, from the frames that hold them
    values = repo.load_channel_range(session, ds, raw, start, stop) if raw else {}
    for name in rest:
        array = derived[name].compute(values) if name in derived else values[name]
        picked = decimate(array, 0, stop - start, max_points)
        out[name] = Decimated(start, stop, picked.index + start, picked.values, picked.bucket_width)
    return {n: out[n] for n in names}


def check_channels(ds: Dataset, names: Sequence[str]) -> list[str]:
    """``names`` split (:func:`_channel_names`) and checked against the stored and derived channels."""
    known = [c.name for c in ds.channels] + list(derived_for(ds.kind, {c.name for c in ds.channels}))
    wanted = _channel_names(names, known)
    missing = [c for c in wanted if c not in known]
    if missing:
        raise Invalid(f"unknown channel(s) {', '.join(missing)}; the channels are: {', '.join(known)}")
    return wanted


def channel_data(
    *,
    session: Session,
    dataset_id: int,
    channels: Sequence[str] | None,
    start: int | None,
    stop: int | None,
    x_channel: str | None,
    x_min: float | None,
    x_max: float | None,
    max_points: int | None,
) -> dict[str, Any]:
    """Channel values over a range, min/max-decimated to ``max_points`` per channel."""
    ds = with_channels(session=session, dataset_id=dataset_id)
    stored = [c.name for c in ds.channels]
    derived = derived_for(ds.kind, set(stored))
    known = stored + list(derived)
    wanted = _channel_names(channels, known) if channels else stored
    missing = [c for c in wanted if c not in known]
    if missing:
        raise Invalid(f"unknown channel(s) {', '.join(missing)}; the channels are: {', '.join(known)}")
    if x_channel is not None and x_channel not in known:
        raise Invalid(f"unknown x channel {x_channel!r}; the channels are: {', '.join(known)}")
    limit = MAX_POINTS_DEFAULT if max_points is None else max_points
    if limit != FULL_RESOLUTION and not 4 <= limit <= MAX_POINTS_LIMIT:
        raise Invalid(f"max_points must be between 4 and {MAX_POINTS_LIMIT}, or 0 for every sample, got {limit}")
    n = ds.n_samples
    lo = 0 if start is None else start
    hi = n if stop is None else stop
    if lo < 0 or hi > n or lo > hi:
        raise Invalid(f"start/stop must satisfy 0 <= start <= stop <= {n}, got start={lo}, stop={hi}")
    full = limit == FULL_RESOLUTION
    if x_channel is None and x_min is None and x_max is None:
        if full:
            limit = _full_resolution(ds.id, lo, hi, len(wanted))
        return _by_index(session=session, ds=ds, wanted=wanted, derived=derived, lo=lo, hi=hi, limit=limit)
    to_load = list(dict.fromkeys(wanted + ([x_channel] if x_channel else [])))
    sources = [s for name in to_load if name in derived for s in derived[name].sources]
    values = repo.load_channels(session, ds, list(dict.fromkeys([n for n in to_load if n not in derived] + sources)))
    for name in to_load:
        if name in derived:
            values[name] = derived[name].compute(values)
    if (x_min is not None or x_max is not None):
        if x_channel is None:
            raise Invalid("x_min/x_max need x (the channel they refer to, e.g. x=time)")
        xs = values[x_channel]
        if x_min is not None:
            lo = max(lo, int(np.searchsorted(xs, x_min, side="left")))
        if x_max is not None:
            hi = min(hi, int(np.searchsorted(xs, x_max, side="right")))
        hi = max(hi, lo)
    if full:
        limit = _full_resolution(ds.id, lo, hi, len(wanted))
    units = {c.name: c.unit for c in ds.channels if c.name in to_load} | {n: d.unit for n, d in derived.items() if n in to_load}
    decimated = (hi - lo) > limit
    out: dict[str, Any] = {
        "dataset_id": ds.id, "start": lo, "stop": hi, "decimated": decimated, "units": units,
        "channels": {}, "index": {} if decimated else None, "x": {} if x_channel else None, "x_channel": x_channel,
    }
    for name in wanted:
        seg = values[name][lo:hi]
        idx = minmax_indices(seg, limit) if decimated else None
        picked = seg[idx] if idx is not None else seg
        out["channels"][name] = _json_floats(picked)
        if idx is not None:
            out["index"][name] = (idx + lo).tolist()
        if x_channel:
            xs = values[x_channel][lo:hi]
            out["x"][name] = _json_floats(xs[idx] if idx is not None else xs)
    return out


def _full_resolution(dataset_id: int, lo: int, hi: int, n_channels: int) -> int:
    """The ``max_points`` that keeps every sample of ``[lo, hi)``, or Invalid when the JSON
    answer would hold more than :data:`FULL_RESOLUTION_LIMIT` values."""
    values = (hi - lo) * n_channels
    if values > FULL_RESOLUTION_LIMIT:
        raise Invalid(f"every sample of {n_channels} channel(s) over {hi - lo} samples is {values} values, more than the "
                      f"{FULL_RESOLUTION_LIMIT} a JSON answer holds; take a narrower range, fewer channels, or the whole "
                      f"record as Parquet (GET /api/v1/datasets/{dataset_id}/parquet)")
    return max(hi - lo, 4)


def _by_index(*, session: Session, ds: Dataset, wanted: list[str], derived: dict, lo: int, hi: int, limit: int) -> dict[str, Any]:
    """:func:`channel_data` of a range of sample indices, through :func:`series` (overviews)."""
    picked = series(session=session, ds=ds, names=wanted, start=lo, stop=hi, max_points=limit)
    units = {c.name: c.unit for c in ds.channels if c.name in wanted} | {n: d.unit for n, d in derived.items() if n in wanted}
    decimated = any(d.bucket_width for d in picked.values())
    return {
        "dataset_id": ds.id, "decimated": decimated, "units": units, "x": None, "x_channel": None,
        # an overview widens the range to its bucket edges: the answer says the range it covers
        "start": min((d.start for d in picked.values()), default=lo), "stop": max((d.stop for d in picked.values()), default=hi),
        "channels": {n: _json_floats(d.values) for n, d in picked.items()},
        "index": {n: d.index.tolist() for n, d in picked.items()} if decimated else None,
    }
