"""Channels and result tables as Apache Parquet files or Arrow IPC streams (pyarrow).

Every column carries its SI unit in its field metadata (``unit``; a view table's columns also
their ``label``), and the schema's metadata key ``ddfs`` holds what the product knows of the
dataset or job as JSON (id, kind, name, rig, meta, sample rate ...). pandas, polars and
pyarrow read both (``pyarrow.parquet.read_schema(path).field("force").metadata[b"unit"]``).

Channels are written at full resolution as float64, a channel shorter than the longest padded
with nulls. The bytes are produced a row group at a time (:data:`ROW_GROUP_ROWS` rows), so a
response streams while later row groups are encoded and never holds the whole file twice.
"""

from __future__ import annotations

import json
import math
from typing import Any, Iterable, Iterator, Literal, Mapping, Sequence

import numpy as np

__all__ = ["Columnar", "Drain", "MEDIA_TYPES", "ROW_GROUP_ROWS", "channels_schema", "channels_table", "channel_batches", "view_table",
           "chunks", "write_batches", "META_KEY"]

Columnar = Literal["parquet", "arrow"]
MEDIA_TYPES = {"parquet": "application/vnd.apache.parquet", "arrow": "application/vnd.apache.arrow.stream"}
EXTENSIONS = {"parquet": ".parquet", "arrow": ".arrows"}
META_KEY = b"ddfs"
#: Rows of a Parquet row group / an Arrow record batch: 2 MiB of one float64 column, below the
#: server's mmap threshold (:data:`ddfs.allocator.MMAP_THRESHOLD_BYTES`), so that each block a
#: streamed channel is decoded into reuses the heap: in 8 MiB blocks, fresh mappings each time,
#: a 10 M-sample channel took 23,000 page faults and 100 ms to decode, against none and 55 ms.
ROW_GROUP_ROWS = 1 << 18
#: Parquet options. Measured signals are noise in their last bits: a general compressor gains
#: little on float64 (zstd 4 % on a 10 M-sample channel, snappy nothing) and a dictionary
#: nothing at all, while either costs the writer and every reader time (writing that channel:
#: 0.81 s with pyarrow's defaults, 0.33 s without both).
PARQUET_OPTIONS = {"compression": "none", "use_dictionary": False}


def _schema_metadata(metadata: Mapping[str, Any]) -> dict[bytes, bytes]:
    return {META_KEY: json.dumps(dict(metadata), default=str, sort_keys=True).encode("utf-8")}


def channels_schema(units: Mapping[str, str], *, metadata: Mapping[str, Any]):
    """The ``pyarrow.Schema`` of channels (float64 each, in the order of ``units``: channel name
    -> SI unit), the dataset's facts under the schema key ``ddfs``."""
    import pyarrow as pa

    fields = [pa.field(name, pa.float64(), metadata={"unit": unit}) for name, unit in units.items()]
    return pa.schema(fields, metadata=_schema_metadata(metadata))


def _padded(values: np.ndarray, n: int):
    """``values`` as a float64 Arrow array of ``n`` rows, null past its end (shared, not copied,
    when it is float64 and whole)."""
    import pyarrow as pa

    values = np.ascontiguousarray(values, dtype=np.float64)
    if len(values) == n:
        return pa.array(values)
    mask = np.zeros(n, dtype=bool)
    mask[len(values):] = True
    return pa.array(np.concatenate([values, np.zeros(n - len(values))]), mask=mask)


def channels_table(columns: Mapping[str, np.ndarray], units: Mapping[str, str], *, metadata: Mapping[str, Any]):
    """A ``pyarrow.Table`` of the channels (float64, nulls where a channel is shorter).

    Parameters
    ----------
    columns : mapping of str to numpy.ndarray
        Channel name -> 1-D values (the arrays are shared, not copied, where they are float64).
    units : mapping of str to str
        Channel name -> SI unit.
    metadata : mapping
        JSON-serialisable facts of the dataset, stored under the schema key ``ddfs``.
    """
    import pyarrow as pa

    n = max((len(v) for v in columns.values()), default=0)
    schema = channels_schema({name: units.get(name, "") for name in columns}, metadata=metadata)
    return pa.Table.from_arrays([_padded(values, n) for values in columns.values()], schema=schema)


def channel_batches(schema, blocks: Iterable[Mapping[str, np.ndarray]]) -> Iterator[Any]:
    """Record batches of ``schema`` from blocks of rows (``{name: values}``, as
    :func:`ddfs.storage.datasets.iter_channel_blocks` gives them): a block has as many rows as
    its longest channel, the others null past their end."""
    import pyarrow as pa

    for block in blocks:
        n = max((len(v) for v in block.values()), default=0)
        yield pa.record_batch([_padded(block[name], n) for name in schema.names], schema=schema)


def _exact(value: Any) -> Any:
    """A view cell's exact value (a rounded cell keeps it beside its text)."""
    return value.get("value") if isinstance(value, Mapping) and "text" in value else value


def _column_array(values: list[Any]):
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, type=pa.int64())
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v) for v in values], type=pa.float64())
    if present and all(isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v) for v in present):
        return pa.array([None if v is None else [float(x) for x in v] for v in values], type=pa.list_(pa.float64()))
    return pa.array([None if v is None else v if isinstance(v, str) else json.dumps(v, default=str) for v in values], type=pa.string())


def view_table(table: Mapping[str, Any], *, metadata: Mapping[str, Any]):
    """A view's table (``{"id", "title", "columns": [{"key", "label", "unit"}], "rows"}``, as the
    pages draw it) as a ``pyarrow.Table``: one column per view column named by its key, with
    the exact values (numbers as float64 or int64, flags as bool, lists of numbers as lists,
    anything else as text), its unit and label in the field metadata."""
    import pyarrow as pa

    arrays, fields = [], []
    for column in table["columns"]:
        key = column["key"]
        arrays.append(_column_array([_exact(row.get(key)) for row in table["rows"]]))
        meta = {"label": str(column.get("label") or key)}
        if column.get("unit") is not None:
            meta["unit"] = str(column["unit"])
        fields.append(pa.field(key, arrays[-1].type, metadata=meta))
    info = {**dict(metadata), "table": table.get("id"), "title": table.get("title"), "note": table.get("note")}
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=_schema_metadata(info)))


class Drain:
    """A write-only, unseekable file whose bytes are taken out as they accumulate (pyarrow
    writes into it; so does the campaign export's zip, a data descriptor after each entry).

    An Arrow IPC writer hands over each column's data as the array's own immutable buffer: it is
    kept as a view, not copied (a 10 M-sample channel is 80 MB); anything else is copied, since
    the writer may reuse the memory it passed."""

    #: An Arrow buffer shorter than this is copied and joined with the pieces around it.
    JOIN_BELOW = 1 << 16

    def __init__(self) -> None:
        import pyarrow as pa

        self._immutable = pa.Buffer
        self._parts: list[bytes | memoryview] = []
        self._position = 0
        self.closed = False

    def write(self, data) -> int:
        chunk = memoryview(data) if isinstance(data, self._immutable) else bytes(data)
        self._parts.append(chunk)
        self._position += len(chunk)
        return len(chunk)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    def take(self) -> Iterator[bytes | memoryview]:
        """The bytes written since the last take, in as few pieces as keep the large Arrow
        buffers uncopied: everything between two of them joined into one piece (a piece costs
        the response a thread hop and a write of its own; a Parquet row group is hundreds)."""
        joined: list[bytes | memoryview] = []
        for part in self._parts:
            if isinstance(part, memoryview) and len(part) >= self.JOIN_BELOW:
                if joined:
                    yield b"".join(joined)
                    joined = []
                yield part
            else:
                joined.append(part)
        if joined:
            yield b"".join(joined)
        self._parts.clear()


def write_batches(schema, batches: Iterable[Any], fmt: Columnar, *, row_group_rows: int = ROW_GROUP_ROWS) -> Iterator[bytes | memoryview]:
    """Record batches of ``schema`` as a Parquet file (a row group per batch of at most
    ``row_group_rows``) or an Arrow IPC stream, in pieces, each batch's as soon as it is written."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = Drain()
    if fmt == "parquet":
        writer = pq.ParquetWriter(sink, schema, store_schema=True, **PARQUET_OPTIONS)
    elif fmt == "arrow":
        writer = pa.ipc.new_stream(sink, schema)
    else:
        raise ValueError(f"format must be 'parquet' or 'arrow', got {fmt!r}")
    with writer:
        for batch in batches:
            if fmt == "parquet":
                writer.write_batch(batch, row_group_size=row_group_rows)
            else:
                writer.write_batch(batch)
            yield from sink.take()
    yield from sink.take()


def chunks(table, fmt: Columnar, *, row_group_rows: int = ROW_GROUP_ROWS) -> Iterator[bytes | memoryview]:
    """The table as a Parquet file or an Arrow IPC stream, in pieces (one per row group)."""
    batches = table.to_batches(max_chunksize=row_group_rows)
    if not batches:  # an empty table: a Parquet file still has its one (empty) row group
        batches = [_empty_batch(table.schema)]
    return write_batches(table.schema, batches, fmt, row_group_rows=row_group_rows)


def _empty_batch(schema):
    import pyarrow as pa

    return pa.record_batch([pa.array([], type=f.type) for f in schema], schema=schema)


def as_bytes(table, fmt: Columnar) -> bytes:
    """:func:`chunks` joined (small tables, zip entries)."""
    return b"".join(chunks(table, fmt))


def units_of(schema: Sequence[Any]) -> dict[str, str]:
    """``{column: unit}`` of a schema written here (for tests and the client)."""
    return {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}
