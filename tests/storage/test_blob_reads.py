"""The blob reads that serve a channel's data in one query (issue 14: each query is a round trip
to PostgreSQL), against the bytes stored: blobs of several chunks, of one, and of none."""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.science.measurement import Measurement
from ddfs.storage import blobs
from ddfs.storage import datasets as repo


def _stored(session) -> dict[str, bytes]:
    rng = np.random.default_rng(7)
    contents = {"several": rng.bytes(2 * blobs.CHUNK_BYTES + 123), "one": rng.bytes(1000), "none": b""}
    return {blobs.put(session, data, codec=f"test-{name}"): data for name, data in contents.items()}


def test_read_many_gives_each_blob_whole_with_its_codec(session):
    stored = _stored(session)
    got = blobs.read_many(session, set(stored))
    assert {sha: data for sha, (_, data) in got.items()} == stored
    assert {codec for codec, _ in got.values()} == {"test-several", "test-one", "test-none"}


def test_read_heads_gives_the_first_chunk_and_the_chunk_count(session):
    stored = _stored(session)
    heads = blobs.read_heads(session, set(stored) | {"0" * 64})  # an unknown digest is left out
    assert set(heads) == set(stored)
    for sha, data in stored.items():
        _, n_chunks, head = heads[sha]
        assert n_chunks == -(-len(data) // blobs.CHUNK_BYTES)
        assert head == data[:blobs.CHUNK_BYTES]


def test_a_range_of_short_and_long_channels_is_the_raw_slice(session):
    rng = np.random.default_rng(8)
    short, long = rng.standard_normal(20_000), np.cumsum(rng.standard_normal(300_001))  # one chunk; several
    m = Measurement.from_arrays({"short": np.concatenate([short, np.zeros(280_001)]), "long": long}, units={"short": "m", "long": "m"},
                                sample_rate=1000.0)
    ds = repo.create(session, kind="sweep_sine", name="ranges", fmt="test", original_filename="ranges.txt", original=b"ranges",
                     original_sha256=None, measurement=m, meta={})
    heads = blobs.read_heads(session, {c.blob_sha256 for c in ds.channels})
    assert sorted(heads[c.blob_sha256][1] > 1 for c in ds.channels) == [False, True]  # both paths taken
    for start, stop in ((0, 20_000), (19_990, 20_010), (250_000, 300_001)):
        got = repo.load_channel_range(session, ds, ["short", "long"], start, stop)
        np.testing.assert_array_equal(got["short"], m.channel("short").values[start:stop])
        np.testing.assert_array_equal(got["long"], long[start:stop])


BYTEA_OID = 17


def test_chunk_bytes_come_from_postgresql_in_binary_form(session):
    """In text form a bytea value comes hex-encoded: twice its bytes, encoded and decoded."""
    from sqlalchemy import event

    stored = _stored(session)
    if session.get_bind().dialect.name != "postgresql":
        pytest.skip("PostgreSQL's result format")
    formats: list[int] = []
    engine = session.get_bind().engine

    def record(conn, cursor, statement, parameters, context, executemany):
        bytea = [i for i, column in enumerate(cursor.description or ()) if column.type_code == BYTEA_OID]
        formats.extend(cursor.pgresult.fformat(i) for i in bytea)

    event.listen(engine, "after_cursor_execute", record)
    try:
        assert {sha: data for sha, (_, data) in blobs.read_many(session, set(stored)).items()} == stored
        assert {sha: head for sha, (_, _, head) in blobs.read_heads(session, set(stored)).items()} == \
            {sha: data[:blobs.CHUNK_BYTES] for sha, data in stored.items()}
        several = next(sha for sha, data in stored.items() if len(data) > blobs.CHUNK_BYTES)
        assert blobs.read(session, several) == stored[several]
        assert blobs.read_range(session, several, 10, blobs.CHUNK_BYTES + 10) == stored[several][10:blobs.CHUNK_BYTES + 10]
    finally:
        event.remove(engine, "after_cursor_execute", record)
    assert formats and set(formats) == {1}  # 1: binary


def test_decoded_channels_are_kept_read_only_by_digest_within_their_bound():
    kept = repo.DecodedChannels(max_bytes=4 * 8000)
    arrays = {f"{i:064x}": np.full(1000, float(i)) for i in range(6)}  # 8000 bytes each
    for sha, values in arrays.items():
        assert kept.put(sha, values) is values
    assert kept.size <= kept.max_bytes and kept.get(f"{0:064x}") is None  # the least recently used went first
    newest = kept.get(f"{5:064x}")
    np.testing.assert_array_equal(newest, np.full(1000, 5.0))
    with pytest.raises(ValueError):  # a caller writing into a kept array raises instead of corrupting it
        newest[0] = 1.0
    too_big = np.zeros(kept.max_bytes // 4 // 8 + 1)
    kept.put("f" * 64, too_big)  # above a quarter of the bound: handed back, not kept
    assert kept.get("f" * 64) is None
