"""Benchmark (issue 3): a 100 x 100 Z_g x X_g grid, vectorised sweep vs a scipy.linalg.eigh loop.

Run: ``python bench/bench_sweep.py``. Prints both times, their ratio and the largest
relative frequency difference. Goal: >= 20x faster than the loop, 1e-9 relative, < 50 ms.

Two loop baselines are timed in the same run, on the same rig:
- "loop (assemble + eigh)": per point, the matrices from the model (``system_matrices``) and
  ``scipy.linalg.eigh(K, M)`` -- what solving the grid point by point costs;
- "loop (eigh only)": ``scipy.linalg.eigh(K, M)`` on matrices built beforehand -- the
  lower bound of any per-point loop.
The rigid-body mode (0 Hz) is compared in absolute terms relative to the highest frequency,
since a relative error of 0 Hz is undefined.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg

from ddfs.science.dynamics import paper_preset, sweep, system_matrices


def _best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    rig = paper_preset()
    Z = np.linspace(0.0, 0.3, 100)
    X = np.linspace(-0.35, 0.35, 100)
    grid = {"Z_g": Z, "X_g": X}

    t_sweep, res = _best_of(lambda: sweep(rig, grid), 5)

    def loop_full():
        out = np.empty((100, 100, 5))
        for i, z in enumerate(Z):
            for j, x in enumerate(X):
                M, K = system_matrices(rig, overrides={"Z_g": z, "X_g": x})
                out[i, j] = scipy.linalg.eigh(K, M, eigvals_only=True)
        return out

    Mb, Kb = system_matrices(rig, overrides=dict(zip(("Z_g", "X_g"), np.meshgrid(Z, X, indexing="ij"))))

    def loop_eigh():
        out = np.empty((100, 100, 5))
        for i in range(100):
            for j in range(100):
                out[i, j] = scipy.linalg.eigh(Kb[i, j], Mb[i, j], eigvals_only=True)
        return out

    t_full, lam = _best_of(loop_full, 1)
    t_eigh, lam2 = _best_of(loop_eigh, 2)
    f_ref = np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi)
    f = np.sort(res.frequencies_hz, axis=-1)
    rel = np.abs(f[..., 1:] - f_ref[..., 1:]) / f_ref[..., 1:]
    rigid = np.abs(f[..., 0] - f_ref[..., 0]) / f_ref[..., -1]
    print(f"grid: 100 x 100 (Z_g 0..0.3 m, X_g -0.35..0.35 m), paper preset, 5 DOF")
    print(f"vectorised sweep (incl. MAC tracking, naming): {t_sweep * 1e3:8.1f} ms")
    print(f"loop (assemble + scipy eigh):                  {t_full * 1e3:8.1f} ms   ratio {t_full / t_sweep:5.1f}x")
    print(f"loop (scipy eigh only):                        {t_eigh * 1e3:8.1f} ms   ratio {t_eigh / t_sweep:5.1f}x")
    print(f"max relative frequency difference (elastic modes): {rel.max():.2e}")
    print(f"rigid mode |f - f_ref| / f_max:                    {rigid.max():.2e} (scipy's round-off; ours is exactly 0)")
    print(f"min tracking MAC between neighbours: {res.tracking_mac_min.min():.5f}")


if __name__ == "__main__":
    main()
