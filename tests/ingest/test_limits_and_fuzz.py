"""Every importer under hostile input: declared sizes refused before they are read, and a
hypothesis fuzz (random bytes, and valid files written by the real writer libraries then
mutated) that must end in a dataset or an IngestError with a message, never another
exception. The limits keep each example's memory bounded; examples are derandomized."""

from __future__ import annotations

import pathlib
import tempfile
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ddfs.ingest import IngestError, IngestLimits, parse_file
from ddfs.ingest.isolated import Isolation, parse_file_isolated
from tests.ingest.writers import uff58_time_record, write_mat5, write_mat73, write_tdms, write_uff

#: Small enough that a mutated length field cannot make one example allocate much; and each
#: example is parsed as the server parses an upload, in a child process with a memory and a
#: time bound (scipy's MAT v5 reader segfaults on some mutated files: in-process, that ended
#: the test run).
FUZZ_LIMITS = IngestLimits(max_channels=64, max_samples_per_channel=100_000, max_samples_total=400_000,
                           max_header_bytes=1 << 16, max_decoded_bytes=8 << 20)
FUZZ_ISOLATION = Isolation(memory_bytes=512 << 20, timeout_s=60.0)
EXAMPLES = 25
T = np.arange(64) * 1e-3


def _valid_files(folder: pathlib.Path) -> dict[str, tuple[str, bytes, dict]]:
    """filename -> (kind, bytes, meta) of one valid file per format."""
    out = {}
    csv = "time [s],force [N],acc [m/s^2]\n" + "".join(f"{t:.6f},{np.sin(t * 90):.6f},{np.cos(t * 90):.6f}\n" for t in T)
    out["run.csv"] = ("hammer", csv.encode(), {})
    write_tdms(folder / "run.tdms", {"g": {"time": (T, {}), "force": (np.sin(T), {}), "acc": (np.cos(T), {})}})
    write_uff(folder / "run.uff", [uff58_time_record("force", 1, 3, np.sin(T * 100), 1e-3, "N", binary=False),
                                   uff58_time_record("acc", 2, 3, np.cos(T * 100), 1e-3, "m/s^2", binary=False)])
    write_mat5(folder / "run5.mat", {"time": T, "force": np.sin(T), "acc": np.cos(T)})
    write_mat73(folder / "run73.mat", {"time": T, "force": np.sin(T), "acc": np.cos(T)})
    for name in ("run.tdms", "run.uff", "run5.mat", "run73.mat"):
        out[name] = ("hammer", (folder / name).read_bytes(), {})
    out["h.txt"] = ("frf", "".join(f"({1 + k * 0.1}+{k * 0.01}j)\n" for k in range(50)).encode(), {"frequency_step": 1.0})
    return out


# Written by the real writers into a folder that is gone once their bytes are read: the
# parametrisation needs them at collection, before any fixture exists.
with tempfile.TemporaryDirectory(prefix="ddfs-fuzz-") as _written:
    VALID = _valid_files(pathlib.Path(_written))


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> pathlib.Path:
    """Where each example's file is written for the parse child (removed after each)."""
    return tmp_path_factory.mktemp("fuzz")


def _parse(folder: pathlib.Path, filename: str, kind: str, data: bytes, meta: dict) -> None:
    path = folder / f"case-{filename}"
    arrays = folder / "case.arrays"
    path.write_bytes(data)
    try:
        parse_file_isolated(path, filename=filename, kind=kind, meta=meta, limits=FUZZ_LIMITS, isolation=FUZZ_ISOLATION, arrays_path=arrays)
    except IngestError as exc:
        assert exc.status in (413, 415, 422) and exc.title and exc.detail
    finally:
        path.unlink(missing_ok=True)
        arrays.unlink(missing_ok=True)


def test_the_valid_files_parse(tmp_path):
    for filename, (kind, data, meta) in VALID.items():
        path = tmp_path / filename
        path.write_bytes(data)
        assert parse_file(path, filename=filename, kind=kind, meta=meta, limits=FUZZ_LIMITS).measurement.channels


@pytest.mark.parametrize("filename", sorted(VALID))
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_mutated_files_give_a_4xx_or_a_dataset(folder, filename, data):
    kind, original, meta = VALID[filename]
    raw = bytearray(original)
    for _ in range(data.draw(st.integers(1, 8), label="mutations")):
        op = data.draw(st.sampled_from(["flip", "cut", "insert", "repeat"]), label="op")
        at = data.draw(st.integers(0, max(len(raw) - 1, 0)), label="at")
        if op == "flip" and raw:
            raw[at] ^= data.draw(st.integers(1, 255), label="mask")
        elif op == "cut":
            raw = raw[:at]
        elif op == "insert":
            raw[at:at] = data.draw(st.binary(min_size=1, max_size=64), label="bytes")
        elif op == "repeat" and raw:
            raw[at:at] = raw[at:at + 256] * data.draw(st.integers(2, 50), label="times")
    _parse(folder, filename, kind, bytes(raw), meta)


@pytest.mark.parametrize("filename", ["x.csv", "x.tdms", "x.uff", "x.mat", "x.txt"])
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.binary(max_size=4096))
def test_random_bytes_give_a_4xx(folder, filename, data):
    _parse(folder, filename, "frf" if filename.endswith(".txt") else "hammer", data, {"frequency_step": 1.0} if filename.endswith(".txt") else {})


def test_tdms_declared_lengths_are_checked_before_reading(tmp_path):
    path = tmp_path / "long.tdms"
    write_tdms(path, {"g": {"time": (np.arange(5000) * 1e-3, {}), "force": (np.zeros(5000), {})}})
    with pytest.raises(IngestError) as info:
        parse_file(path, filename="long.tdms", kind="hammer", limits=IngestLimits(max_samples_per_channel=1000))
    assert info.value.status == 413 and "declares a channel of 5000 samples" in info.value.detail


def test_restore_refuses_an_entry_over_its_limit(tmp_path):
    from sqlalchemy import create_engine

    from ddfs.storage.backup import BackupLimits, RestoreError, restore_database

    bomb = tmp_path / "bomb.zip"
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("manifest.json", "{}")
        zf.writestr("tables/datasets.jsonl", b"\0" * (4 << 20))  # 4 MiB of zeros in a few kB
    assert bomb.stat().st_size < 20_000
    with pytest.raises(RestoreError, match=r"declares 4 MiB; at most 1 MiB per entry are accepted \(DDFS_MAX_DECODED_MB\)"):
        restore_database(create_engine("sqlite://"), bomb, limits=BackupLimits(max_entry_bytes=1 << 20))
    not_zip = tmp_path / "not.zip"
    not_zip.write_bytes(b"PK\x03\x04" + b"\xff" * 100)
    with pytest.raises(RestoreError, match="not a readable zip"):
        restore_database(create_engine("sqlite://"), not_zip)
