"""Encoding of a channel's min/max overview (:class:`ddfs.science.decimation.Overview`) into
blob bytes, and back.

The overview is stored as a blob of its own beside the channel's array blob
(``dataset_channels.overview_sha256``), written in the same transaction as the channel, so a
whole-record plot reads a tenth of the bytes and decodes none of the raw samples. Layout: a
little-endian ``uint32`` header length, the JSON header (``n`` and each level's width and bucket
count), then per level its six arrays (int64 indices, float64 values), the whole compressed with
zstd at level 1.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import zstandard

from ddfs.science.decimation import Overview, OverviewLevel

CODEC = "minmax-overview-1"
_FIELDS = (("min_index", "<i8"), ("min_value", "<f8"), ("max_index", "<i8"), ("max_value", "<f8"), ("first", "<f8"), ("last", "<f8"))


def encode(overview: Overview) -> bytes:
    header = json.dumps({"n": overview.n, "levels": [[lv.width, lv.n_buckets] for lv in overview.levels]}).encode()
    parts = [struct.pack("<I", len(header)), header]
    for level in overview.levels:
        parts += [np.ascontiguousarray(getattr(level, name), dtype=dtype).tobytes() for name, dtype in _FIELDS]
    return zstandard.ZstdCompressor(level=1).compress(b"".join(parts))


def decode(payload: bytes, codec: str = CODEC) -> Overview:
    """Inverse of :func:`encode`; refuses codecs it does not know rather than guessing."""
    if codec != CODEC:
        raise ValueError(f"unknown overview codec {codec!r}; this build reads {CODEC!r}")
    raw = zstandard.ZstdDecompressor().decompress(payload)
    (size,) = struct.unpack_from("<I", raw)
    header = json.loads(raw[4: 4 + size])
    at, levels = 4 + size, []
    for width, k in header["levels"]:
        arrays = {}
        for name, dtype in _FIELDS:
            arrays[name] = np.frombuffer(raw, dtype=dtype, count=k, offset=at)
            at += 8 * k
        levels.append(OverviewLevel(width=width, **arrays))
    return Overview(header["n"], tuple(levels))
