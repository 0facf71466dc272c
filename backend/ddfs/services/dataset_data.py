"""A stored dataset as its views see it (``ddfs/pages/figures/datasets/``): its channels with
units (stored and derived), and the reads a figure needs, bound to one session.

The views never see the ORM or the store: they ask for decimated series over a range (read
from the overviews where they suffice), for whole channels (FRF lines, modal tables), or for
channels picked at the samples another one's decimation kept (scatter plots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
from sqlalchemy.orm import Session

from ddfs.ingest import KINDS
from ddfs.science.decimation import Decimated, minmax_indices
from ddfs.services import channel_data
from ddfs.services import datasets as dataset_service
from ddfs.services.derived_channels import derived_for
from ddfs.services.errors import Invalid
from ddfs.storage import datasets as repo
from ddfs.storage.models import Dataset


@dataclass(frozen=True)
class ChannelInfo:
    name: str
    unit: str
    minimum: float | None = None
    maximum: float | None = None
    description: str = ""


@dataclass
class DatasetData:
    """One dataset and the reads of its views (one session, one request)."""

    session: Session
    ds: Dataset
    channels: dict[str, ChannelInfo] = field(init=False)
    derived: tuple[str, ...] = field(init=False)
    _raw: dict[str, np.ndarray] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        stored = {c.name: ChannelInfo(c.name, c.unit, c.minimum, c.maximum) for c in self.ds.channels}
        extra = derived_for(self.ds.kind, set(stored))
        self.channels = stored | {n: ChannelInfo(n, d.unit, description=d.description) for n, d in extra.items()}
        self.derived = tuple(extra)

    # ---------- what the dataset is ----------
    @property
    def id(self) -> int:
        return self.ds.id

    @property
    def kind(self) -> str:
        return self.ds.kind

    @property
    def n_samples(self) -> int:
        return self.ds.n_samples

    @property
    def meta(self) -> Mapping[str, Any]:
        return self.ds.meta or {}

    @property
    def abscissa(self) -> str | None:
        """The kind's abscissa channel when the dataset stores it (``time``, ``frequency``)."""
        spec = KINDS.get(self.ds.kind)
        name = spec.abscissa if spec else None
        if name is None and "time" in self.channels and self.ds.kind == "friction":
            name = "time"  # a friction run (the raw layouts) is a time record
        return name if name in self.channels else None

    @property
    def uniform_time(self) -> bool:
        """Sampled at a fixed rate: time is ``t0 + index / sample_rate`` (nothing to decode)."""
        return self.abscissa == "time" and bool(self.ds.sample_rate) and self.channels["time"].minimum is not None

    def check(self, names: Sequence[str]) -> list[str]:
        """``names`` checked against the channels (a 422 naming the unknown ones)."""
        return channel_data.check_channels(self.ds, names)

    # ---------- reads ----------
    def raw(self, names: Sequence[str]) -> dict[str, np.ndarray]:
        """Whole channels, stored or derived (decoded once per request)."""
        extra = derived_for(self.ds.kind, {c.name for c in self.ds.channels})
        need = [n for n in dict.fromkeys(list(names) + [s for n in names if n in extra for s in extra[n].sources]) if n not in self._raw and n not in extra]
        if need:
            self._raw.update(repo.load_channels(self.session, self.ds, need))
        for n in names:
            if n in extra and n not in self._raw:
                self._raw[n] = extra[n].compute(self._raw)
        return {n: self._raw[n] for n in names}

    def series(self, names: Sequence[str], start: int, stop: int, max_points: int) -> dict[str, Decimated]:
        """:func:`ddfs.services.channel_data.series`: decimated over ``[start, stop)``, from the overviews where they suffice."""
        return channel_data.series(session=self.session, ds=self.ds, names=names, start=start, stop=stop, max_points=max_points)

    def x_of(self, decimated: Decimated) -> np.ndarray:
        """The abscissa (SI) at the samples ``decimated`` kept: the sample index for a record
        without one, ``t0 + index / fs`` for uniform sampling, else the stored values."""
        if self.abscissa is None:
            return decimated.index.astype(float)
        if self.uniform_time:
            return self.channels["time"].minimum + decimated.index / self.ds.sample_rate
        return self.raw([self.abscissa])[self.abscissa][decimated.index]

    def index_range(self, x_min: float | None, x_max: float | None) -> tuple[int, int]:
        """The samples ``[start, stop)`` whose abscissa lies in ``[x_min, x_max]`` (the whole
        record for None), one more each side so the drawn line reaches the view's edges."""
        n = self.ds.n_samples
        if x_min is None and x_max is None:
            return 0, n
        if x_min is not None and x_max is not None and x_min > x_max:
            raise Invalid(f"x_min ({x_min}) must not exceed x_max ({x_max})")
        if self.abscissa is None:
            lo = 0 if x_min is None else math.floor(x_min)
            hi = n if x_max is None else math.ceil(x_max) + 1
        elif self.uniform_time:
            t0, fs = self.channels["time"].minimum, self.ds.sample_rate
            lo = 0 if x_min is None else math.floor((x_min - t0) * fs) - 1
            hi = n if x_max is None else math.ceil((x_max - t0) * fs) + 2
        else:
            xs = self.raw([self.abscissa])[self.abscissa]
            lo = 0 if x_min is None else int(np.searchsorted(xs, x_min, side="left")) - 1
            hi = n if x_max is None else int(np.searchsorted(xs, x_max, side="right")) + 1
        lo, hi = min(max(lo, 0), n), min(max(hi, 0), n)
        if hi - lo < 2:  # a zoom inside one sample interval still draws its two samples
            lo, hi = max(0, min(lo, n - 2)), min(n, max(lo, 0) + 2)
        return lo, hi

    def paired(self, y: str, xs: Sequence[str], max_points: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``y`` min/max-decimated over the record and the channels ``xs`` at exactly the samples
        kept (a scatter of y against x pairs true samples): (indices, values by name incl. y)."""
        values = self.raw([y, *xs])
        idx = minmax_indices(values[y], max_points)
        return idx, {n: v[idx] for n, v in values.items()}


def dataset_data(*, session: Session, dataset_id: int) -> DatasetData:
    """The dataset's :class:`DatasetData` (NotFound when there is none)."""
    return DatasetData(session, dataset_service.with_channels(session=session, dataset_id=dataset_id))
