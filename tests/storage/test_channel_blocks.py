"""A whole channel read block by block as an export streams it (decoded from the blob chunks as
they are read), against the arrays stored: channels of several blocks and of one, a channel
shorter than the others, a block boundary inside a chunk, the earlier one-frame codec."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from ddfs.export import columnar
from ddfs.science.measurement import Measurement
from ddfs.storage import arrays, blobs
from ddfs.storage import datasets as repo


@pytest.mark.parametrize("piece_bytes", [1000, 333_333, 1 << 20, 1 << 26])
@pytest.mark.parametrize("n", [0, 5, arrays.FRAME_SAMPLES, 3 * arrays.FRAME_SAMPLES + 17])
def test_iter_decoded_gives_the_array_in_blocks_whatever_the_pieces(n, piece_bytes):
    values = np.cumsum(np.random.default_rng(n).standard_normal(n))
    payload = arrays.encode(values)
    pieces = (payload[i:i + piece_bytes] for i in range(0, len(payload), piece_bytes))
    blocks = list(arrays.iter_decoded(pieces, arrays.CODEC, 2 * arrays.FRAME_SAMPLES))
    assert [len(b) for b in blocks] == [min(2 * arrays.FRAME_SAMPLES, n - i) for i in range(0, n, 2 * arrays.FRAME_SAMPLES)]
    np.testing.assert_array_equal(np.concatenate(blocks) if blocks else np.empty(0), values)


def test_iter_decoded_reads_the_one_frame_codec_and_refuses_a_short_payload():
    values = np.random.default_rng(1).standard_normal(1000)
    whole = arrays._shuffle(values)
    import zstandard

    payload = zstandard.ZstdCompressor(level=1).compress(whole)
    blocks = list(arrays.iter_decoded(iter([payload]), arrays.CODEC_WHOLE, arrays.FRAME_SAMPLES))
    np.testing.assert_array_equal(np.concatenate(blocks), values)
    cut = arrays.encode(np.arange(2 * arrays.FRAME_SAMPLES, dtype=float))[:-10]
    with pytest.raises(ValueError, match="ends at byte"):
        list(arrays.iter_decoded(iter([cut]), arrays.CODEC, arrays.FRAME_SAMPLES))
    with pytest.raises(ValueError, match="whole number"):
        list(arrays.iter_decoded(iter([arrays.encode(values)]), arrays.CODEC, 1000))


def test_channel_blocks_are_the_stored_channels_and_a_short_one_ends_early(session):
    rng = np.random.default_rng(2)
    n, block = 5 * arrays.FRAME_SAMPLES + 321, 2 * arrays.FRAME_SAMPLES
    long, short = np.cumsum(rng.standard_normal(n)), rng.standard_normal(arrays.FRAME_SAMPLES + 7)
    m = Measurement.from_arrays({"long": long, "short": np.zeros(n)}, units={"long": "m", "short": "N"}, sample_rate=1000.0)
    ds = repo.create(session, kind="sweep_sine", name="blocks", fmt="test", original_filename="blocks.txt", original=b"blocks",
                     original_sha256=None, measurement=m, meta={})
    # a channel shorter than the others (an FRF's coherence on a coarser grid, say)
    channel = next(c for c in ds.channels if c.name == "short")
    channel.blob_sha256, channel.length = blobs.put(session, arrays.encode(short), codec=arrays.CODEC), len(short)
    session.flush()
    got = list(repo.iter_channel_blocks(session, ds, ["short", "long"], block))
    assert [len(b["long"]) for b in got] == [block, block, n - 2 * block]
    np.testing.assert_array_equal(np.concatenate([b["long"] for b in got]), long)
    assert [len(b["short"]) for b in got] == [len(short), 0, 0]
    np.testing.assert_array_equal(got[0]["short"], short)
    # as Arrow: nulls past the short channel's end, the same table as one built whole
    schema = columnar.channels_schema({"short": "N", "long": "m"}, metadata={"dataset_id": ds.id})
    streamed = pa.Table.from_batches(list(columnar.channel_batches(schema, got)))
    assert streamed["long"].to_numpy().tolist() == long.tolist()
    assert streamed["short"].null_count == n - len(short)
    assert streamed["short"].to_numpy(zero_copy_only=False)[:len(short)].tolist() == short.tolist()
