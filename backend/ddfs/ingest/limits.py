"""What one upload may cost, checked before the work is done.

A small hostile file can declare a huge one: an HDF5 dataset of 16 GB in a few kB, a gzip
stream that inflates a thousandfold, a CSV header of 20,000 columns that becomes 20,000
channels. Each importer checks what the file *declares* against these limits before it
allocates or decompresses anything, and the refusal names the limit and its setting.
The values come from :class:`ddfs.settings.Settings` (``DDFS_MAX_*``); the defaults here are
the settings' defaults.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import IngestError


@dataclass(frozen=True)
class IngestLimits:
    """Upper bounds for one uploaded file.

    Attributes
    ----------
    max_channels : int
        Channels (columns, variables, records) of one dataset.
    max_samples_per_channel : int
        Samples of one channel.
    max_samples_total : int
        Samples summed over every channel (8 bytes each once parsed).
    max_header_bytes : int
        Bytes of a text file's header block (comments, the header row, a units row).
    max_decoded_bytes : int
        Bytes a binary container (HDF5/MAT v7.3, MAT v5, TDMS) may declare or inflate to.
    max_json_depth : int
        Nesting depth of a JSON document sent with the file (``meta``) or in a request body.
    max_meta_bytes : int
        Bytes of a dataset's ``meta`` as JSON (what the file says about itself merged with
        the caller's): metadata, not data. Every list of datasets carries it, and a backup
        row holds it whole.
    """

    max_channels: int = 256
    max_samples_per_channel: int = 50_000_000
    max_samples_total: int = 100_000_000
    max_header_bytes: int = 1 << 20
    max_decoded_bytes: int = 1 << 30
    max_json_depth: int = 32
    max_meta_bytes: int = 256 << 10

    def check_channels(self, n: int, *, what: str = "the file") -> None:
        if n > self.max_channels:
            raise IngestError("Too many channels", f"{what} has {n} channels; at most {self.max_channels} are accepted "
                              f"(DDFS_MAX_CHANNELS)", status=422)

    def check_samples(self, lengths: list[int], *, what: str = "the file") -> None:
        """``lengths``: the declared number of samples of each channel."""
        self.check_channels(len(lengths), what=what)
        longest = max(lengths, default=0)
        if longest > self.max_samples_per_channel:
            raise IngestError("Too many samples", f"{what} declares a channel of {longest} samples; at most "
                              f"{self.max_samples_per_channel} per channel are accepted (DDFS_MAX_SAMPLES_PER_CHANNEL)", status=413)
        total = int(np.sum(np.asarray(lengths, dtype=np.float64)))
        if total > self.max_samples_total:
            raise IngestError("Too many samples", f"{what} declares {total} samples in all; at most {self.max_samples_total} "
                              "are accepted (DDFS_MAX_SAMPLES_TOTAL)", status=413)

    def check_decoded(self, n_bytes: float, *, what: str) -> None:
        if n_bytes > self.max_decoded_bytes:
            raise IngestError("Declared size too large", f"{what} declares {n_bytes / 2**20:.0f} MiB of data; at most "
                              f"{self.max_decoded_bytes / 2**20:.0f} MiB are accepted (DDFS_MAX_DECODED_MB)", status=413)


    def check_text(self, n_chars: float, *, what: str) -> None:
        """Text a file declares (a MATLAB ``char`` array, a TDMS property) that would go to
        ``meta``: ``n_chars`` characters are at least as many bytes of JSON."""
        if n_chars > self.max_meta_bytes:
            raise IngestError("Metadata too large", f"{what} declares {n_chars:.0f} characters of text; a dataset's meta may hold "
                              f"at most {self.max_meta_bytes // 1024} KiB (DDFS_MAX_META_KB)", status=413)

    def check_meta(self, meta: Any, *, what: str = "the dataset's meta") -> None:
        """``meta`` (JSON-serialisable) against :attr:`max_meta_bytes`, as stored."""
        size = meta_bytes(meta)
        if size > self.max_meta_bytes:
            raise IngestError("Metadata too large", f"{what} is {size / 1024:.0f} KiB as JSON; at most {self.max_meta_bytes // 1024} "
                              "KiB are accepted (DDFS_MAX_META_KB): meta is for what describes a run, data belongs in channels",
                              status=413)


DEFAULT_LIMITS = IngestLimits()


def meta_bytes(meta: Any) -> int:
    """Size of ``meta`` as the store's JSON column holds it (UTF-8, compact)."""
    return len(json.dumps(meta, ensure_ascii=False, separators=(",", ":"), default=str).encode("utf-8", "surrogatepass"))


_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


def json_text_depth(text: str | bytes) -> int:
    """Nesting depth of a JSON text, found without parsing it (so a document nested 100,000
    deep costs a scan, not a RecursionError): brackets outside strings, summed up."""
    raw = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    bare = np.frombuffer(_STRING.sub(b'""', raw), dtype=np.uint8)
    steps = np.zeros(bare.shape, dtype=np.int32)
    steps[(bare == ord("[")) | (bare == ord("{"))] = 1
    steps[(bare == ord("]")) | (bare == ord("}"))] = -1
    return int(np.cumsum(steps).max(initial=0))


def check_json_depth(text: str | bytes, *, limit: int, what: str) -> None:
    depth = json_text_depth(text)
    if depth > limit:
        raise IngestError("Nested too deep", f"{what} is nested {depth} levels deep; at most {limit} are accepted "
                          "(DDFS_MAX_JSON_DEPTH)", status=422)
