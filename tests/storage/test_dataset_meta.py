"""A dataset row's configuration (``x_g``, ``z_g``) from its meta, on SQLite and PostgreSQL: a
finite number only, by the one rule the jobs read meta with (:func:`ddfs.ingest.validate.meta_number`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddfs.ingest.validate import meta_number
from ddfs.science.measurement import Measurement
from ddfs.storage import datasets as repo


@pytest.mark.parametrize("value, number", [(0.3, 0.3), (-1, -1.0), (0, 0.0), (True, None), (False, None), ("0.3", None),
                                           (None, None), (math.nan, None), (math.inf, None), (-math.inf, None),
                                           (10 ** 400, None), ([0.3], None)])
def test_a_meta_number_is_a_finite_number_and_anything_else_is_none(value, number):
    assert meta_number({"X_g": value}, "X_g") == number
    assert meta_number({}, "X_g") is None


def test_a_dataset_whose_meta_says_no_finite_configuration_is_stored_without_one(session):
    # Upload and PATCH refuse these; a kind's output meta, or meta stored before those checks, may
    # hold them (NaN and inf too, on SQLite: PostgreSQL's JSON refuses them). A 400-digit integer
    # raised OverflowError here before.
    m = Measurement.from_arrays({"time": np.arange(4) / 10.0, "y": np.zeros(4)}, units={"time": "s", "y": "m"}, sample_rate=10.0)
    for x_g, z_g in ((10 ** 400, -10 ** 400), (True, "0.3")):
        ds = repo.create(session, kind="sweep_sine", name="derived", fmt="derived", original_filename="derived.csv", original=None,
                         original_sha256=None, measurement=m, meta={"X_g": x_g, "Z_g": z_g})
        session.expire(ds)
        assert (ds.x_g, ds.z_g) == (None, None)
    ok = repo.create(session, kind="sweep_sine", name="measured", fmt="derived", original_filename="measured.csv", original=None,
                     original_sha256=None, measurement=m, meta={"X_g": 0.2, "Z_g": 0})
    session.expire(ok)
    assert (ok.x_g, ok.z_g) == (0.2, 0.0)
