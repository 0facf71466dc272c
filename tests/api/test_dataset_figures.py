"""GET /api/v1/datasets/{id}/figures: each kind's declared views, server-built, units on every
axis, numbers as Plotly typed arrays; bad requests are 4xx naming the problem."""

from __future__ import annotations

import base64

import numpy as np
import pytest

from ddfs.ingest import KINDS
from ddfs.pages.figures.datasets import view_module
from tests.api.helpers import sweep_csv, upload_ok
from tests.tolerances import ROUND_OFF_RTOL


def decoded(spec: dict) -> np.ndarray:
    assert spec["dtype"] == "f8"
    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype="<f8")


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_declares_views_that_resolve(kind):
    assert KINDS[kind].views and all(callable(view_module(v).build) for v in KINDS[kind].views)


def test_the_time_figure_has_units_on_every_axis_and_the_records_envelope(client):
    content, cols = sweep_csv(n=5001)
    ds = upload_ok(client, content, kind="sweep_sine", meta='{"inputs": ["u1"], "outputs": ["y1", "y2"]}')
    r = client.get(f"/api/v1/datasets/{ds['id']}/figures", params={"max_points": 400})
    assert r.status_code == 200, r.text
    (fig,) = r.json()["figures"]
    layout = fig["figure"]["layout"]
    axes = [k for k in layout if k.startswith(("xaxis", "yaxis"))]
    assert [layout[k]["title"]["text"] for k in axes] == ["time (s)", "u1 (V)", "y1 (m)", "y2 (m)"]
    for trace in fig["figure"]["data"]:
        x, y = decoded(trace["x"]), decoded(trace["y"])
        raw = cols[trace["name"]]
        assert x.size == y.size <= 400 and x[-1] == pytest.approx(cols["time"][-1], rel=ROUND_OFF_RTOL)
        assert y.max() == raw.max() and y.min() == raw.min()
    assert fig["refetch"]["zoom"] and [c["value"] for c in fig["refetch"]["choices"]] == ["u1", "y1", "y2"]


def test_a_zoom_answers_the_one_figure_for_the_visible_range(client):
    content, cols = sweep_csv(n=5001)
    ds = upload_ok(client, content, kind="sweep_sine")
    r = client.get(f"/api/v1/datasets/{ds['id']}/figures", params={"view": "time", "x_min": 1.0, "x_max": 1.2, "channels": ["y2"]})
    assert r.status_code == 200, r.text
    (fig,) = r.json()["figures"]
    (trace,) = fig["figure"]["data"]
    x = decoded(trace["x"])
    assert trace["name"] == "y2" and x[0] <= 1.0 and x[-1] >= 1.2 and np.allclose(np.diff(x), 1e-3)
    assert fig["figure"]["layout"]["xaxis"]["range"] == [1.0, 1.2]


@pytest.mark.parametrize("params, status, words", [
    ({"view": "nope"}, 422, "no figure 'nope'"),
    ({"view": "time", "channels": ["nope"]}, 422, "unknown channel(s) nope"),
    ({"max_points": 2}, 422, "max_points"),
    ({"x_min": 2.0, "x_max": 1.0}, 422, "x_min"),
])
def test_bad_figure_requests_are_422_naming_the_problem(client, params, status, words):
    ds = upload_ok(client, sweep_csv(n=300)[0], kind="sweep_sine")
    r = client.get(f"/api/v1/datasets/{ds['id']}/figures", params=params)
    assert r.status_code == status and words in r.text, r.text


def test_figures_of_a_missing_dataset_are_404(client):
    assert client.get("/api/v1/datasets/999999/figures").status_code == 404
