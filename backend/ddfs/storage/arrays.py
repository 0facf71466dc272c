"""Encoding of float64 channel arrays into blob bytes, and back.

Measured signals are noisy, so general-purpose compressors gain little on raw float64 bytes.
Shuffling the bytes first (all first bytes, then all second bytes, ...) puts the slowly varying
sign/exponent bytes together, which compress well; zstd at level 1 does that at about 1 GB/s,
an order of magnitude faster than zlib, which matters for the upload budget (an upload
should cost at most twice a bare CSV parse, bench/bench_upload.py). Nothing is pickled: the
payload is plain little-endian float64.

The array is cut into frames of :data:`FRAME_SAMPLES` samples, each shuffled and compressed on
its own, behind a small index of their compressed sizes: a fine zoom into a long record
(:func:`decode_range`) decompresses the frames it covers, not the whole channel. Blobs of the
earlier one-frame codec (:data:`CODEC_WHOLE`) still decode.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Iterator

import numpy as np
import zstandard

from ddfs.science.decimation import OVERVIEW_MIN_SAMPLES, build_overview
from ddfs.storage import overviews

if TYPE_CHECKING:
    from ddfs.ingest.isolated import FileSpan

CODEC = "f64le-shuffle-zstd1-frames"
CODEC_WHOLE = "f64le-shuffle-zstd1"
FRAME_SAMPLES = 1 << 16
_ITEM = 8
_HEAD = struct.Struct("<QII")  # samples, samples per frame, frames
#: Bytes that always hold the header and the frame index (a billion samples need 122 KiB).
HEAD_BYTES_MAX = 1 << 18


def _shuffle(raw: np.ndarray) -> bytes:
    return raw.view(np.uint8).reshape(-1, _ITEM).T.copy().data


def _unshuffle(data: bytes) -> np.ndarray:
    out = np.empty(len(data) // _ITEM, dtype="<f8")
    _unshuffle_into(data, out)
    return out


def _unshuffle_into(data: bytes, out: np.ndarray) -> None:
    """Write the samples of one decompressed frame into ``out`` (float64, as many samples).

    One byte plane at a time (a contiguous read, a strided write): 30 % faster than copying the
    transposed planes at once, and no array is allocated on the way (fresh pages fault)."""
    planes = np.frombuffer(data, dtype=np.uint8).reshape(_ITEM, -1)
    target = out.view(np.uint8).reshape(-1, _ITEM)
    for k in range(_ITEM):
        target[:, k] = planes[k]


def encode(values: np.ndarray) -> bytes:
    """Compress a 1-D float64 array, frame by frame."""
    raw = np.ascontiguousarray(values, dtype="<f8").ravel()
    compressor = zstandard.ZstdCompressor(level=1)
    frames = [compressor.compress(_shuffle(raw[i:i + FRAME_SAMPLES])) for i in range(0, raw.shape[0], FRAME_SAMPLES)]
    index = np.array([len(f) for f in frames], dtype="<u8").tobytes()
    return b"".join([_HEAD.pack(raw.shape[0], FRAME_SAMPLES, len(frames)), index, *frames])


def _frames(payload: bytes) -> tuple[int, int, np.ndarray, int]:
    n, per_frame, count = _HEAD.unpack_from(payload)
    sizes = np.frombuffer(payload, dtype="<u8", count=count, offset=_HEAD.size).astype(np.int64)
    return n, per_frame, sizes, _HEAD.size + 8 * count


def frame_span(head: bytes, start: int, stop: int) -> tuple[int, int, int, int]:
    """Where samples ``[start, stop)`` lie in a payload whose first bytes are ``head`` (the header
    and frame index; the first chunk always holds them): the byte range of the frames that
    hold them, and the sample range those frames cover."""
    n, per_frame, sizes, body = _frames(head)
    start, stop = max(0, min(start, n)), max(0, min(stop, n))
    first, last = start // per_frame, max(start, stop - 1) // per_frame
    offsets = body + np.concatenate(([0], np.cumsum(sizes)))
    return int(offsets[first]), int(offsets[min(last + 1, len(sizes))]), first * per_frame, min(n, (last + 1) * per_frame)


def decode_frames(data: bytes) -> np.ndarray:
    """The samples of consecutive whole frames (the bytes :func:`frame_span` names)."""
    decompressor = zstandard.ZstdDecompressor()
    parts, at = [], 0
    while at < len(data):
        reader = decompressor.decompressobj()
        chunk = reader.decompress(data[at:])
        parts.append(_unshuffle(chunk))
        at = len(data) - len(reader.unused_data)
    return np.concatenate(parts) if len(parts) > 1 else (parts[0] if parts else np.empty(0))


def decode_range(payload: bytes, codec: str, start: int, stop: int) -> np.ndarray:
    """``values[start:stop]`` of an encoded array, decompressing only the frames that hold it."""
    if codec == CODEC_WHOLE:
        return decode(payload, codec)[start:stop]
    if codec != CODEC:
        raise ValueError(f"unknown array codec {codec!r}; this build reads {CODEC!r} and {CODEC_WHOLE!r}")
    n, per_frame, sizes, body = _frames(payload)
    start, stop = max(0, start), min(n, stop)
    if stop <= start:
        return np.empty(0)
    first, last = start // per_frame, (stop - 1) // per_frame
    offsets = body + np.concatenate(([0], np.cumsum(sizes)))
    values = np.empty(min(n, (last + 1) * per_frame) - first * per_frame, dtype="<f8")
    _decode_frames_into(memoryview(payload), offsets[first:last + 2], values)
    return values[start - first * per_frame: stop - first * per_frame]


def _decode_frames_into(data: memoryview, offsets: np.ndarray, out: np.ndarray) -> None:
    """Decode the consecutive frames at byte ``offsets`` of ``data`` (one more offset than
    frames: each frame's start, then the last one's end) into ``out``, one after another."""
    decompressor = zstandard.ZstdDecompressor()
    at = 0
    for lo, hi in zip(offsets[:-1].tolist(), offsets[1:].tolist()):
        raw = decompressor.decompress(data[lo:hi])
        samples = len(raw) // _ITEM
        _unshuffle_into(raw, out[at:at + samples])
        at += samples
    if at != len(out):
        raise ValueError(f"the frames hold {at} samples where their index promises {len(out)}")


def iter_decoded(chunks: Iterable[bytes], codec: str, block_samples: int) -> Iterator[np.ndarray]:
    """The samples of an encoded array given as consecutive pieces of its bytes (the store's
    chunks), ``block_samples`` at a time (the last block shorter), each decoded as soon as the
    bytes of its frames have come: a whole channel streams out without being held decoded.

    ``block_samples`` is a multiple of the payload's frame length (a block is whole frames)."""
    pieces = iter(chunks)
    if codec == CODEC_WHOLE:
        values = decode(b"".join(pieces), codec)
        for start in range(0, len(values), block_samples):
            yield values[start:start + block_samples]
        return
    if codec != CODEC:
        raise ValueError(f"unknown array codec {codec!r}; this build reads {CODEC!r} and {CODEC_WHOLE!r}")
    pending, base = bytearray(), 0  # bytes not yet decoded, and where they begin in the payload

    def have(end: int) -> None:
        while base + len(pending) < end:
            piece = next(pieces, None)
            if piece is None:
                raise ValueError(f"the encoded array ends at byte {base + len(pending)}; its index promises {end}")
            pending.extend(piece)

    have(_HEAD.size)
    n, per_frame, count = _HEAD.unpack_from(pending)
    if block_samples % per_frame:
        raise ValueError(f"a block of {block_samples} samples is not a whole number of {per_frame}-sample frames")
    have(_HEAD.size + 8 * count)
    _, _, sizes, body = _frames(bytes(pending[:_HEAD.size + 8 * count]))
    offsets = body + np.concatenate(([0], np.cumsum(sizes)))
    per_block = block_samples // per_frame
    for first in range(0, count, per_block):
        last = min(count, first + per_block)
        have(int(offsets[last]))
        values = np.empty(min(n, last * per_frame) - first * per_frame, dtype="<f8")
        _decode_frames_into(memoryview(pending), offsets[first:last + 1] - base, values)
        del pending[:int(offsets[last]) - base]
        base = int(offsets[last])
        yield values


def decode(payload: bytes, codec: str = CODEC) -> np.ndarray:
    """Inverse of :func:`encode`; refuses codecs it does not know rather than guessing."""
    if codec == CODEC_WHOLE:
        return _unshuffle(zstandard.ZstdDecompressor().decompress(payload))
    if codec != CODEC:
        raise ValueError(f"unknown array codec {codec!r}; this build reads {CODEC!r} and {CODEC_WHOLE!r}")
    n = _HEAD.unpack_from(payload)[0]
    return decode_range(payload, codec, 0, n) if n else np.empty(0)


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
    minimum, maximum = finite_range(values)
    overview = overviews.encode(build_overview(values)) if values.shape[0] >= OVERVIEW_MIN_SAMPLES else None
    return EncodedChannel(payload, hashlib.sha256(payload).hexdigest(), minimum, maximum,
                          overview, hashlib.sha256(overview).hexdigest() if overview is not None else None)


def finite_range(values: np.ndarray) -> tuple[float | None, float | None]:
    """The smallest and largest finite value (None, None when there is none)."""
    if values.size == 0:
        return None, None
    low, high = float(values.min()), float(values.max())
    if np.isfinite(low) and np.isfinite(high):  # no NaN or infinity: no masked copy needed
        return low, high
    finite = values[np.isfinite(values)]
    return (float(finite.min()), float(finite.max())) if finite.size else (None, None)
