"""Benchmark (issue 3): a 100 x 100 Z_g x X_g grid, vectorised sweep vs a scipy.linalg.eigh loop.

Run: ``python bench/bench_sweep.py``. Goal: >= 20x faster than the loop, frequencies equal to
1e-9 relative, the whole grid in < 50 ms on one core (everything here runs on one thread).

The sweep (``ddfs.science.dynamics.sweep``) returns, per grid point, the frequencies and the
mass-normalised shapes, tracked by MAC and named. Baselines, timed in the same run on the
same rig, each solving the grid point by point:

- "eigh, shapes": ``scipy.linalg.eigh(K, M)`` on matrices built beforehand: the same output
  as the sweep (frequencies and shapes), without tracking or names;
- "eigh, frequencies only": ``scipy.linalg.eigh(K, M, eigvals_only=True)``: less output than
  the sweep gives, the strictest baseline;
- "assemble + eigh": the model's matrices per point, then eigh: solving a grid without a
  vectorised model.

Everything is timed twice: in a plain Python process, and after
``ddfs.allocator.keep_freed_memory()``, which ``ddfs serve``, ``ddfs worker`` and the job
processes call at start-up (the sweep's temporaries then stop costing page faults; the
loops are timed again in that state too, so each ratio compares like with like).
The rigid-body mode (0 Hz) is compared in absolute terms relative to the highest frequency,
since a relative error of 0 Hz is undefined.
"""

from __future__ import annotations

import resource
import time

import numpy as np
import scipy.linalg

from ddfs.allocator import keep_freed_memory
from ddfs.science.dynamics import sweep, system_matrices
from ddfs.science.presets import paper_preset


def _best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        out = None  # free the previous result first, as a server does between requests
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _faults() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def main() -> None:
    rig = paper_preset()
    Z = np.linspace(0.0, 0.3, 100)
    X = np.linspace(-0.35, 0.35, 100)
    grid = {"Z_g": Z, "X_g": X}

    def timed_sweep():
        sweep(rig, grid)  # warm
        f0 = _faults()
        t, res = _best_of(lambda: sweep(rig, grid), 10)
        return t, res, (_faults() - f0) / 10

    # the plain-process sweep first, before the baselines' allocations change the heap's state
    plain = timed_sweep()
    Mb, Kb = system_matrices(rig, overrides=dict(zip(("Z_g", "X_g"), np.meshgrid(Z, X, indexing="ij"))))

    def loop_full():
        out = np.empty((100, 100, 5))
        for i, z in enumerate(Z):
            for j, x in enumerate(X):
                M, K = system_matrices(rig, overrides={"Z_g": z, "X_g": x})
                out[i, j] = scipy.linalg.eigh(K, M, eigvals_only=True)
        return out

    def loop_shapes():
        out = np.empty((100, 100, 5))
        for i in range(100):
            for j in range(100):
                out[i, j], _ = scipy.linalg.eigh(Kb[i, j], Mb[i, j])
        return out

    def loop_values():
        out = np.empty((100, 100, 5))
        for i in range(100):
            for j in range(100):
                out[i, j] = scipy.linalg.eigh(Kb[i, j], Mb[i, j], eigvals_only=True)
        return out

    t_full, lam = _best_of(loop_full, 1)
    rows = []
    for state in ("plain process", "keep_freed_memory()"):
        if state != "plain process" and not keep_freed_memory():
            print("keep_freed_memory() is not available on this C library; second pass skipped")
            break
        t_sweep, res, faults = plain if state == "plain process" else timed_sweep()
        t_shapes, _ = _best_of(loop_shapes, 2)
        t_values, _ = _best_of(loop_values, 2)
        rows.append((state, t_sweep, faults, t_shapes, t_values))

    f_ref = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    f = np.sort(res.frequencies_hz, axis=-1)
    rel = np.abs(f[..., 1:] - f_ref[..., 1:]) / f_ref[..., 1:]
    rigid = np.abs(f[..., 0] - f_ref[..., 0]) / f_ref[..., -1]
    print("grid: 100 x 100 (Z_g 0..0.3 m, X_g -0.35..0.35 m), paper preset, 5 DOF; one thread")
    print(f"loop, assemble + scipy eigh (frequencies only): {t_full * 1e3:8.1f} ms")
    for state, t_sweep, faults, t_shapes, t_values in rows:
        print(f"-- {state}")
        print(f"   vectorised sweep (frequencies, shapes, MAC tracking, names): {t_sweep * 1e3:6.1f} ms"
              f"  ({faults:.0f} page faults per sweep)")
        print(f"   loop, scipy eigh, shapes           {t_shapes * 1e3:7.1f} ms   ratio {t_shapes / t_sweep:5.1f}x")
        print(f"   loop, scipy eigh, frequencies only {t_values * 1e3:7.1f} ms   ratio {t_values / t_sweep:5.1f}x")
        print(f"   loop, assemble + scipy eigh                        ratio {t_full / t_sweep:5.1f}x")
    print(f"max relative frequency difference (elastic modes): {rel.max():.2e}   (goal 1e-9)")
    print(f"rigid mode |f - f_ref| / f_max:                    {rigid.max():.2e} (scipy's round-off; ours is exactly 0)")
    print(f"min tracking MAC between neighbours: {res.tracking_mac_min.min():.5f}")


if __name__ == "__main__":
    main()
