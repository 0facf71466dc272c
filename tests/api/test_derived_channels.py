"""Channels derived on read: a sync_error run's y2 - y1 and tracking errors, computed on every
sample before decimation (decimating y1 and y2 apart and subtracting would pair other samples)."""

from __future__ import annotations

import io

import numpy as np

from tests.api.helpers import upload


def _sync_run(n: int = 30_011, fs: float = 5000.0) -> tuple[bytes, dict[str, np.ndarray]]:
    rng = np.random.default_rng(3)
    t = np.arange(n) / fs
    ref = 0.05 * t  # a 50 mm/s move
    cols = {"time": t, "y1_ref": ref, "y1": ref + 2e-6 * np.sin(40 * t) + rng.normal(0, 1e-7, n),
            "y2_ref": ref, "y2": ref - 3e-6 * np.sin(40 * t) + rng.normal(0, 1e-7, n)}
    buf = io.StringIO()
    buf.write("time,y1_ref,y1,y2_ref,y2\n")
    np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g")
    return buf.getvalue().encode(), cols


def test_sync_error_and_tracking_errors_are_derived_from_every_sample(client):
    content, cols = _sync_run()
    ds = upload(client, content, kind="sync_error", meta='{"X_g": 0.0}').json()
    full = client.get(f"/api/v1/datasets/{ds['id']}/data",
                      params={"channels": ["sync_error", "tracking_error_y1", "tracking_error_y2"], "max_points": 1_000_000}).json()
    assert full["decimated"] is False and full["units"] == {"sync_error": "m", "tracking_error_y1": "m", "tracking_error_y2": "m"}
    np.testing.assert_array_equal(full["channels"]["sync_error"], cols["y2"] - cols["y1"])
    np.testing.assert_array_equal(full["channels"]["tracking_error_y1"], cols["y1"] - cols["y1_ref"])
    np.testing.assert_array_equal(full["channels"]["tracking_error_y2"], cols["y2"] - cols["y2_ref"])
    # Decimated for a plot: the envelope of the difference itself, over the whole record.
    few = client.get(f"/api/v1/datasets/{ds['id']}/data", params={"channels": "sync_error", "max_points": 1000}).json()
    err = cols["y2"] - cols["y1"]
    assert few["decimated"] is True and max(few["channels"]["sync_error"]) == err.max() and min(few["channels"]["sync_error"]) == err.min()
    assert few["index"]["sync_error"][-1] == len(err) - 1
    # Listed channels are the stored ones: a derived channel is only sent when asked for.
    assert set(client.get(f"/api/v1/datasets/{ds['id']}/data", params={"max_points": 10}).json()["channels"]) == set(cols)


def test_derived_names_exist_only_for_their_kind(client):
    content, _ = _sync_run(200)
    ds = upload(client, content, kind="sweep_sine", meta='{"inputs": ["y1_ref"], "outputs": ["y1"]}').json()
    r = client.get(f"/api/v1/datasets/{ds['id']}/data", params={"channels": "sync_error"})
    assert r.status_code == 422 and "unknown channel" in r.json()["detail"]
