"""Encoding of float64 channel arrays into blob bytes, and back.

Measured signals are noisy, so general-purpose compressors gain little on raw float64 bytes.
Shuffling the bytes first (all first bytes, then all second bytes, ...) puts the slowly varying
sign/exponent bytes together, which compress well; zstd at level 1 does that at about 1 GB/s,
an order of magnitude faster than zlib, which matters for the upload budget (issue 2: upload
<= 2x a bare CSV parse). Nothing is pickled: the payload is plain little-endian float64.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import zstandard

from ddfs.science.decimation import OVERVIEW_MIN_SAMPLES, build_overview
from ddfs.storage import overviews

if TYPE_CHECKING:
    from ddfs.ingest.isolated import FileSpan

CODEC = "f64le-shuffle-zstd1"
_ITEM = 8


def encode(values: np.ndarray) -> bytes:
    """Compress a 1-D float64 array."""
    raw = np.ascontiguousarray(values, dtype="<f8")
    shuffled = raw.view(np.uint8).reshape(-1, _ITEM).T.copy()
    return zstandard.ZstdCompressor(level=1).compress(shuffled.data)


def decode(payload: bytes, codec: str = CODEC) -> np.ndarray:
    """Inverse of :func:`encode`; refuses codecs it does not know rather than guessing."""
    if codec != CODEC:
        raise ValueError(f"unknown array codec {codec!r}; this build reads {CODEC!r}")
    raw = np.frombuffer(zstandard.ZstdDecompressor().decompress(payload), dtype=np.uint8)
    return raw.reshape(_ITEM, -1).T.copy().view("<f8").ravel()


@dataclass(frozen=True)
class EncodedChannel:
    """One channel ready for the store: its encoded array (the bytes, or where a parse child
    wrote them), that array's digest and range."""

    payload: "bytes | FileSpan"
    sha256: str
    minimum: float | None
    maximum: float | None
    #: The encoded min/max overview of a long channel (storage/overviews.py), None for a short one.
    overview: bytes | None = None
    overview_sha256: str | None = None


def encode_channel(values: np.ndarray) -> EncodedChannel:
    """Encode and hash one channel's array and its overview (CPU work, no database; safe on any
    thread, and light to import in a parse child)."""
    payload = encode(values)
    finite = values[np.isfinite(values)]
    overview = overviews.encode(build_overview(values)) if values.shape[0] >= OVERVIEW_MIN_SAMPLES else None
    return EncodedChannel(payload, hashlib.sha256(payload).hexdigest(),
                          float(finite.min()) if finite.size else None, float(finite.max()) if finite.size else None,
                          overview, hashlib.sha256(overview).hexdigest() if overview is not None else None)
