"""Writer round trips: write a Measurement, parse it like an upload, get the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.ingest import parse_file
from ddfs.ingest.writers import write_measurement, write_uff
from ddfs.science.dynamics import frf
from ddfs.science.presets import paper_preset
from ddfs.science.measurement import Measurement
from ddfs.science.virtual_bench import accel_run, friction_points, hammer_test, sync_error_run
from tests.tolerances import VB_WRITER_RTOL


@pytest.fixture(scope="module")
def records():
    p = paper_preset()
    rng = np.random.default_rng(11)
    return {
        "hammer": hammer_test(p, rng, Z_g=0.15, n_hits=2, hit_interval_s=0.5),
        "friction": friction_points(p, rng),
        "accel_run": accel_run(p, rng, accelerations=(1.0,)),
        "sync_error": sync_error_run(p, rng, duration_s=0.2),
    }


def _same(parsed: Measurement, original: Measurement) -> None:
    assert parsed.names == original.names
    for c in original.channels:
        got = parsed.channel(c.name)
        assert got.unit == c.unit
        scale = max(float(np.abs(c.values).max()), 1e-300)
        np.testing.assert_allclose(got.values, c.values, rtol=0, atol=VB_WRITER_RTOL * scale * 4)


# UFF 58 holds time records with short entity names: not steady-state friction tables, and
# not 'acceleration' (12 characters; the writer refuses it, tested below).
ROUND_TRIPS = [(kind, fmt) for kind in ("hammer", "accel_run", "sync_error", "friction") for fmt in ("csv", "tdms", "uff")
               if not (fmt == "uff" and kind in ("accel_run", "friction"))]


@pytest.mark.parametrize("kind, fmt", ROUND_TRIPS)
def test_write_then_parse_gives_the_same_numbers(tmp_path, records, kind, fmt):
    r = records[kind]
    path = write_measurement(r.measurement, tmp_path / f"{r.name}.{fmt}")
    ds = parse_file(path, filename=path.name, kind=kind, meta=r.meta)
    _same(ds.measurement, r.measurement)
    if r.measurement.sample_rate:
        assert ds.measurement.sample_rate == pytest.approx(r.measurement.sample_rate, rel=VB_WRITER_RTOL)


def test_uff_frf_records_round_trip(tmp_path):
    p = paper_preset()
    f = np.arange(1, 401) * 1.25
    arrays = {"frequency": f}
    for loc in ("c1.y", "c3.z"):
        h = frf(p, input="c1.y", output=loc, frequency_hz=f, quantity="accelerance")
        name = "H_" + loc.replace(".", "")
        arrays[f"{name}_re"], arrays[f"{name}_im"] = h.real, h.imag
    m = Measurement.from_arrays(arrays, units={"frequency": "Hz", **{k: "m/s^2/N" for k in arrays if k != "frequency"}})
    path = write_uff(m, tmp_path / "frf.uff")
    ds = parse_file(path, filename=path.name, kind="frf")
    for name in m.complex_names():
        np.testing.assert_allclose(ds.measurement.complex(name), m.complex(name), rtol=VB_WRITER_RTOL * 4)
    np.testing.assert_allclose(ds.measurement["frequency"], f, rtol=VB_WRITER_RTOL * 4)


def test_uff_refuses_names_longer_than_an_entity_name(tmp_path):
    m = Measurement.from_arrays({"time": np.arange(4) * 0.5, "a_very_long_name": np.ones(4)}, sample_rate=2.0)
    with pytest.raises(ValueError, match="a_very_long_name"):
        write_uff(m, tmp_path / "bad.uff")
