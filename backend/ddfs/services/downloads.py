"""A dataset's files as downloaded: its original bytes, or (for one with no original, or on
request) its channels as CSV in SI units. The other formats are :mod:`ddfs.services.exports`."""

from __future__ import annotations

from typing import Iterator

import numpy as np
from sqlalchemy.orm import Session

from ddfs.ingest import csv_header
from ddfs.ingest.csv_writer import column_blocks_csv
from ddfs.services.datasets import get, with_channels
from ddfs.services.errors import Conflict
from ddfs.storage import arrays, blobs
from ddfs.storage import datasets as repo
from ddfs.storage.models import Dataset


def original_chunks(factory, sha256: str) -> Iterator[bytes]:
    """The stored original bytes, chunk by chunk, from a session of their own (a streamed
    response outlives the request's session)."""
    with factory() as s:
        yield from blobs.iter_bytes(s, sha256)


def original_file(*, session: Session, dataset_id: int) -> Dataset:
    """The dataset whose original bytes :func:`original_chunks` streams; one with no original
    (made by a job, ``sha256`` None) is checked for :func:`csv_chunks` instead."""
    ds = get(session=session, dataset_id=dataset_id)
    if ds.sha256 is None:
        _check_one_length(ds)
    return ds


#: Rows a dataset's CSV reads at a time: whole frames of the channels' codec, so that each is
#: decompressed once; written :data:`CSV_WRITE_ROWS` at a time, so that the text in memory stays
#: a few MB whatever the record's length.
CSV_READ_ROWS = 2 * arrays.FRAME_SAMPLES
CSV_WRITE_ROWS = 8192


def _check_one_length(ds: Dataset) -> None:
    lengths = {c.name: c.length for c in ds.channels}
    if len(set(lengths.values())) > 1:
        raise Conflict(f"the channels of dataset {ds.id} differ in length ({lengths}); a CSV table needs one row count: "
                       "read them through /data")


def csv_file(*, session: Session, dataset_id: int) -> Dataset:
    """The dataset whose channels :func:`csv_chunks` writes as CSV (404, or 409 when they
    differ in length), checked before a response starts."""
    ds = with_channels(session=session, dataset_id=dataset_id)
    _check_one_length(ds)
    return ds


def csv_chunks(factory, dataset_id: int) -> Iterator[bytes]:
    """The dataset's channels as CSV (``name [unit]`` headers, SI; the one CSV writer,
    :func:`ddfs.ingest.csv_writer.column_blocks_csv`),
    produced a block of rows at a time from a session of its own (a streamed response outlives
    the request's session)."""
    with factory() as s:
        ds = repo.get_with_channels(s, dataset_id)
        if ds is None:  # deleted since the request was checked
            return
        names = [c.name for c in ds.channels]
        rows = ds.channels[0].length if ds.channels else 0

        def blocks() -> Iterator[list[np.ndarray]]:
            for start in range(0, rows, CSV_READ_ROWS):
                values = repo.load_channel_range(s, ds, names, start, min(rows, start + CSV_READ_ROWS))
                read = len(values[names[0]])
                for lo in range(0, read, CSV_WRITE_ROWS):
                    yield [values[n][lo:lo + CSV_WRITE_ROWS] for n in names]

        yield from column_blocks_csv(csv_header(ds.channels), blocks())
