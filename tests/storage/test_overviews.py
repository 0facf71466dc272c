"""The min/max overview stored beside each long channel, on SQLite and PostgreSQL: written with
the channel, read for a whole record or a coarse zoom without the raw samples, its envelope the
raw data's min/max per display bucket with the last sample kept, removed with its dataset, and
built by migration 0006 for channels stored before it."""

from __future__ import annotations

import numpy as np
import pytest
from sqlalchemy import func, select

from ddfs.science.decimation import OVERVIEW_MIN_SAMPLES
from ddfs.science.measurement import Measurement
from ddfs.services import channel_data as service
from ddfs.storage import datasets as repo
from ddfs.storage.database import make_engine, make_session_factory, session_scope
from ddfs.storage.migrate import downgrade, upgrade
from ddfs.storage.models import Blob, DatasetChannel

FS = 10_000.0
N_LONG = 250_007  # divides into no overview level


def _record(n: int, seed: int = 0) -> Measurement:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    y = np.cumsum(rng.standard_normal(n))
    y[-1] = y.max() + 5.0  # the last sample is the record's maximum: it must be drawn
    return Measurement.from_arrays({"time": t, "y": y}, units={"time": "s", "y": "m"}, sample_rate=FS)


def _store(session, m: Measurement, name: str):
    return repo.create(session, kind="sweep_sine", name=name, fmt="test", original_filename=f"{name}.txt",
                       original=f"overview test {name}".encode(), original_sha256=None, measurement=m, meta={})


def _check_envelope(raw: np.ndarray, got, max_points: int) -> None:
    assert got.index.size <= max_points and got.bucket_width > 0
    np.testing.assert_array_equal(got.values, raw[got.index])
    assert got.index[0] == got.start and got.index[-1] == got.stop - 1
    edges = np.append(np.arange(got.start, got.stop, got.bucket_width), got.stop)
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = got.values[(got.index >= lo) & (got.index < hi)]
        assert inside.min() == raw[lo:hi].min() and inside.max() == raw[lo:hi].max()


def test_a_long_channel_is_stored_with_its_overview_and_drawn_from_it(session, monkeypatch):
    m = _record(N_LONG)
    ds = _store(session, m, "long")
    short = _store(session, _record(OVERVIEW_MIN_SAMPLES - 1, seed=1), "short")
    assert all(c.overview_sha256 for c in ds.channels) and not any(c.overview_sha256 for c in short.channels)
    raw = m.channel("y").values

    def no_raw(*args, **kwargs):  # a whole record and a coarse zoom never decode the raw samples
        raise AssertionError("raw samples decoded")

    monkeypatch.setattr(repo, "load_channels", no_raw)
    whole = service.series(session=session, ds=ds, names=["y"], start=0, stop=N_LONG, max_points=1400)["y"]
    _check_envelope(raw, whole, 1400)
    assert whole.stop == N_LONG and whole.values[-1] == raw[-1]  # the record to its last sample
    coarse = service.series(session=session, ds=ds, names=["y"], start=50_001, stop=190_003, max_points=1000)["y"]
    _check_envelope(raw, coarse, 1000)
    assert coarse.start <= 50_001 and coarse.stop >= 190_003
    monkeypatch.undo()
    fine = service.series(session=session, ds=ds, names=["y"], start=100_000, stop=110_000, max_points=1400)["y"]
    assert (fine.start, fine.stop) == (100_000, 110_000)  # a fine zoom: the raw samples, exactly the range


def test_deleting_the_dataset_deletes_its_overviews(session):
    ds = _store(session, _record(N_LONG, seed=2), "gone")
    shas = {c.overview_sha256 for c in ds.channels}
    repo.delete(session, ds)
    session.flush()
    assert session.scalar(select(func.count()).select_from(Blob).where(Blob.sha256.in_(shas))) == 0


@pytest.mark.parametrize("fresh_db_url", ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)], indirect=True)
def test_migration_0006_builds_the_overviews_of_channels_stored_before_it(fresh_db_url):
    engine = make_engine(fresh_db_url)
    try:
        upgrade(engine)
        factory = make_session_factory(engine)
        m = _record(N_LONG, seed=3)
        with session_scope(factory) as s:
            ds_id = _store(s, m, "before").id
            expected = {c.name: c.overview_sha256 for c in repo.get(s, ds_id).channels}
        downgrade(engine, "0005")
        upgrade(engine)
        with session_scope(factory) as s:
            ds = repo.get(s, ds_id)
            assert {c.name: c.overview_sha256 for c in ds.channels} == expected  # the same bytes as at upload
            got = service.series(session=s, ds=ds, names=["y"], start=0, stop=N_LONG, max_points=1400)["y"]
            _check_envelope(m.channel("y").values, got, 1400)
            assert s.scalar(select(func.count()).select_from(DatasetChannel).where(DatasetChannel.overview_sha256.is_(None))) == 0
    finally:
        engine.dispose()


def test_a_fine_zoom_decodes_only_the_frames_of_its_range(session, monkeypatch):
    from ddfs.storage import arrays

    m = _record(N_LONG, seed=4)
    ds = _store(session, m, "frames")
    raw = m.channel("y").values
    decoded = []
    real = arrays.decode_frames
    monkeypatch.setattr(arrays, "decode_frames", lambda data: decoded.append(len(data)) or real(data))
    for start, stop in ((100_000, 110_000), (arrays.FRAME_SAMPLES - 3, arrays.FRAME_SAMPLES + 3), (N_LONG - 7, N_LONG)):
        got = repo.load_channel_range(session, ds, ["y"], start, stop)["y"]
        np.testing.assert_array_equal(got, raw[start:stop])
    y = next(c for c in ds.channels if c.name == "y")
    whole = session.get(Blob, y.blob_sha256).size
    assert decoded[0] < whole / 3 and decoded[2] < whole / 3  # one frame of the four
    assert decoded[1] < 0.6 * whole  # a range across a frame edge: the two frames beside it


def test_blobs_of_the_one_frame_codec_still_decode(session):
    import zstandard

    from ddfs.storage import arrays, blobs

    values = np.random.default_rng(5).standard_normal(70_001)
    payload = zstandard.ZstdCompressor(level=1).compress(values.astype("<f8").view(np.uint8).reshape(-1, 8).T.copy().data)
    sha = blobs.put(session, payload, codec=arrays.CODEC_WHOLE)
    np.testing.assert_array_equal(arrays.decode(blobs.read(session, sha), arrays.CODEC_WHOLE), values)
    np.testing.assert_array_equal(arrays.decode_range(blobs.read(session, sha), arrays.CODEC_WHOLE, 5, 9), values[5:9])
