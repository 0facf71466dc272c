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
from typing import Any, Iterator, Literal, Mapping, Sequence

import numpy as np

__all__ = ["Columnar", "MEDIA_TYPES", "ROW_GROUP_ROWS", "channels_table", "view_table", "chunks", "META_KEY"]

Columnar = Literal["parquet", "arrow"]
MEDIA_TYPES = {"parquet": "application/vnd.apache.parquet", "arrow": "application/vnd.apache.arrow.stream"}
EXTENSIONS = {"parquet": ".parquet", "arrow": ".arrows"}
META_KEY = b"ddfs"
#: Rows of a Parquet row group / an Arrow record batch: 8 MiB of one float64 column.
ROW_GROUP_ROWS = 1 << 20
#: Parquet options. Measured signals are noise in their last bits: a general compressor gains
#: little on float64 (zstd 4 % on a 10 M-sample channel, snappy nothing) and a dictionary
#: nothing at all, while either costs the writer and every reader time (writing that channel:
#: 0.81 s with pyarrow's defaults, 0.33 s without both).
PARQUET_OPTIONS = {"compression": "none", "use_dictionary": False}


def _schema_metadata(metadata: Mapping[str, Any]) -> dict[bytes, bytes]:
    return {META_KEY: json.dumps(dict(metadata), default=str, sort_keys=True).encode("utf-8")}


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
    arrays, fields = [], []
    for name, values in columns.items():
        values = np.ascontiguousarray(values, dtype=np.float64)
        if len(values) < n:
            mask = np.zeros(n, dtype=bool)
            mask[len(values):] = True
            values = np.concatenate([values, np.zeros(n - len(values))])
            arrays.append(pa.array(values, mask=mask))
        else:
            arrays.append(pa.array(values))
        fields.append(pa.field(name, pa.float64(), metadata={"unit": units.get(name, "")}))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=_schema_metadata(metadata)))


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


class _Drain:
    """A write-only file whose bytes are taken out as they accumulate (pyarrow writes into it)."""

    def __init__(self) -> None:
        self._parts: list[bytes] = []
        self._position = 0
        self.closed = False

    def write(self, data) -> int:
        chunk = bytes(data)
        self._parts.append(chunk)
        self._position += len(chunk)
        return len(chunk)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    def take(self) -> bytes:
        out = b"".join(self._parts)
        self._parts.clear()
        return out


def chunks(table, fmt: Columnar, *, row_group_rows: int = ROW_GROUP_ROWS) -> Iterator[bytes]:
    """The table as a Parquet file or an Arrow IPC stream, in pieces (one per row group)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = _Drain()
    if fmt == "parquet":
        writer = pq.ParquetWriter(sink, table.schema, store_schema=True, **PARQUET_OPTIONS)
    elif fmt == "arrow":
        writer = pa.ipc.new_stream(sink, table.schema)
    else:
        raise ValueError(f"format must be 'parquet' or 'arrow', got {fmt!r}")
    with writer:
        for start in range(0, max(table.num_rows, 1), row_group_rows):
            piece = table.slice(start, row_group_rows)
            if fmt == "parquet":
                writer.write_table(piece, row_group_size=row_group_rows)
            else:
                for batch in piece.to_batches(max_chunksize=row_group_rows):
                    writer.write_batch(batch)
            out = sink.take()
            if out:
                yield out
    tail = sink.take()
    if tail:
        yield tail


def as_bytes(table, fmt: Columnar) -> bytes:
    """:func:`chunks` joined (small tables, zip entries)."""
    return b"".join(chunks(table, fmt))


def units_of(schema: Sequence[Any]) -> dict[str, str]:
    """``{column: unit}`` of a schema written here (for tests and the client)."""
    return {f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in schema}
