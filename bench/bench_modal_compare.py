"""Benchmark (issue 17): ``modal_compare``'s science over the demo's 9 configurations with trend
curves of 200 points per axis, against the goal of 0.5 s, and against a point-by-point baseline.

Run: ``python bench/bench_modal_compare.py``.

The measured modes are the exact modes of a perturbed paper rig with shapes at the 12 corner
accelerometer directions, so the pairing is by MAC (the more expensive path). Timed:

- "modal_compare": :func:`ddfs.science.comparison.compare_modes` with the ``paper`` and
  ``two_dof`` models of one revision: pairing at every configuration, Table 4's rows and
  errors, and the MAC-tracked trend curves (one 200-point Z_g sweep per measured X_g and one
  200-point X_g sweep per measured Z_g, per model);
- "point by point": the same trend curves as a Python user would compute them without the
  vectorised sweep: ``scipy.linalg.eigh(K, M)`` at every grid point and a MAC match with the
  previous point (``scipy.optimize.linear_sum_assignment``), plus the same pairing.

It also prints the size of the result's JSON (the job stores it; the largest view a page
receives is built from it).
"""

from __future__ import annotations

import json
import time

import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from ddfs.science.comparison import MeasuredConfiguration, MeasuredMode, ModelCase, compare_modes, pair_modes
from ddfs.science.dynamics import location_vector, modes, system_matrices
from ddfs.science.presets import paper_preset
from ddfs.science.virtual_bench import configurations

GOAL_S = 0.5
POINTS = 200
SENSORS = [f"c{k}.{d}" for k in range(1, 5) for d in "xyz"]


def measured_campaign(truth):
    out = []
    for z, x in configurations(truth):
        res = modes(truth, Z_g=z, X_g=x)
        ms = [MeasuredMode(float(f), {s: float(location_vector(truth, s, X_g=x, Z_g=z) @ res.shapes[:, j]) for s in SENSORS})
              for j, f in enumerate(res.frequencies_hz) if f > 0]
        out.append(MeasuredConfiguration(z, x, tuple(ms)))
    return out


def point_by_point(cases, configs):
    """The baseline: pairing as in compare_modes, then every trend point solved and MAC-matched alone."""
    for case in cases:
        for cfg in configs:
            pair_modes(case.params, cfg, model=case.model)
        zs = sorted({c.Z_g for c in configs})
        xs = sorted({c.X_g for c in configs})
        for axis, span, fixed_values, other in (("Z_g", zs, xs, "X_g"), ("X_g", xs, zs, "Z_g")):
            for fixed in fixed_values:
                prev = None
                for v in np.linspace(span[0], span[-1], POINTS):
                    M, K = system_matrices(case.params.with_changes(**{axis: v, other: fixed}), model=case.model)
                    w, phi = scipy.linalg.eigh(K, M)
                    weighted = np.sqrt(np.diag(M))[:, None] * phi
                    if prev is not None:
                        macs = (prev.T @ weighted) ** 2
                        _, col = linear_sum_assignment(-macs)
                        weighted = weighted[:, col]
                    prev = weighted


def best_of(fn, repeat=5):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    rig = paper_preset()
    truth = rig.with_changes(k_e1=rig.k_e1 * 1.3, k_bx=rig.k_bx * 0.75, k_bz=rig.k_bz * 1.1)
    configs = measured_campaign(truth)
    cases = [ModelCase(rig, "paper", 1), ModelCase(rig, "two_dof", 1)]
    compare_modes(cases, configs, trend_points=POINTS)  # warm-up (imports, caches)
    t_ours, out = best_of(lambda: compare_modes(cases, configs, trend_points=POINTS))
    t_base, _ = best_of(lambda: point_by_point(cases, configs), repeat=2)
    size = len(json.dumps(out.to_dict()))
    print(f"modal_compare, {len(configs)} configurations, {len(cases)} model cases, trends {POINTS} points per axis "
          f"({len(out.trends)} curves), pairing by {sorted({p['method'] for p in out.pairings})}")
    print(f"  modal_compare    {1e3 * t_ours:8.1f} ms   goal < {1e3 * GOAL_S:.0f} ms: {'met' if t_ours < GOAL_S else 'NOT met'} "
          f"({t_ours / GOAL_S:.2f} of the budget)")
    print(f"  point by point   {1e3 * t_base:8.1f} ms   ratio {t_base / t_ours:.1f}x")
    print(f"  result JSON      {size / 1e3:8.1f} kB")


if __name__ == "__main__":
    main()
