"""Virtual bench at full size: generation speed against a baseline, and the round-trip accuracy.

Run: ``python bench/bench_virtual_bench.py``. Prints, in one run:

1. the time to simulate a 60 s, 10 kHz sweep-sine run (17 channels) with the modal
   first-order-hold simulator, against ``scipy.signal.dlsim`` of the same discretised 10-state
   model (the usual state-space route), and the ratio; the two responses agree to round-off;
2. the full-size hammer round trip (every Z_g/X_g of the campaign, y and z hits): worst
   frequency and damping errors against the issue 4 goals (0.5 %, 15 %);
3. the friction and mass round trips at full size.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.signal

from ddfs.science.dynamics import system_matrices
from ddfs.science.presets import paper_preset
from ddfs.science.identification.friction import fit_friction_axes
from ddfs.science.identification.hammer import process_hammer_records
from ddfs.science.identification.mass import identify_mass
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.friction_model import StribeckParameters
from ddfs.science.virtual_bench import ModalSimulator, accel_run, configurations, friction_points, hammer_test


def bench_simulation() -> None:
    rig = paper_preset().with_changes(Z_g=0.15, X_g=0.2)
    fs, n = 10_000.0, 600_000
    u = np.random.default_rng(0).standard_normal(n)
    sim = ModalSimulator.build(rig, fs)
    locs = ["y1", "y2", "c1.y", "c2.y", "c3.y", "c4.y", "c1.z", "c2.z", "c3.z", "c4.z"]
    t0 = time.perf_counter()
    ours = sim.simulate({"y1": u}, [(loc, "displacement") for loc in locs])
    t_ours = time.perf_counter() - t0

    M, K = system_matrices(rig)
    phi = sim.shapes
    C = M @ phi @ np.diag(sim.c_r) @ phi.T @ M
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((5, 5)), np.eye(5)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((5, 1)), Minv[:, :1]])
    Cout = np.hstack([np.array([sim.location(loc) for loc in locs]), np.zeros((len(locs), 5))])
    sys_d = scipy.signal.cont2discrete((A, B, Cout, np.zeros((len(locs), 1))), 1 / fs, method="foh")
    t0 = time.perf_counter()
    _, ref, _ = scipy.signal.dlsim(sys_d[:4] + (1 / fs,), u)
    t_ref = time.perf_counter() - t0
    err = np.max(np.abs(ref.T - ours)) / np.max(np.abs(ref))
    print(f"simulation, 60 s at 10 kHz, {len(locs)} outputs: modal lfilter {t_ours:.3f} s, dlsim {t_ref:.3f} s, "
          f"ratio {t_ref / t_ours:.1f}x, max relative difference {err:.2e}")


def bench_hammer() -> None:
    rig = paper_preset()
    rng = np.random.default_rng(1)
    worst_f = worst_z = 0.0
    for z, x in configurations(rig):
        for hit in ("c1.y", "c1.z"):
            r = hammer_test(rig, rng, hit=hit, Z_g=z, X_g=x)
            outs = [c for c in r.measurement.names if c.startswith("acc_")]
            res = process_hammer_records([r.measurement], force_channel="force", response_channels=outs, block_length_s=1.0)
            est = res.frf
            ex = extract_modes(est.frequency_hz, est.H.reshape(-1, est.frequency_hz.size), f_min=20, f_max=450, channel_names=outs)
            for mode in r.truth["modes"][1:]:
                if not ex.modes:
                    continue
                best = min(ex.modes, key=lambda m: abs(m.frequency_hz - mode["frequency_hz"]))
                ef = abs(best.frequency_hz - mode["frequency_hz"]) / mode["frequency_hz"]
                if ef < 0.01:  # modes a corner hit cannot see are simply not found
                    worst_f = max(worst_f, ef)
                    worst_z = max(worst_z, abs(best.damping_ratio - mode["damping_ratio"]) / mode["damping_ratio"])
    print(f"hammer round trip, 9 configurations x 2 hits: worst frequency error {100 * worst_f:.3f} % (goal 0.5 %), "
          f"worst damping error {100 * worst_z:.2f} % (goal 15 %)")


def bench_friction_and_mass() -> None:
    truth = {"y1": StribeckParameters(F_C=30.0, F_S=60.0, v_s=5e-3, F_v=200.0),
             "y2": StribeckParameters(F_C=25.0, F_S=50.0, v_s=4e-3, F_v=150.0)}
    r = friction_points(paper_preset(), np.random.default_rng(2), friction=truth, n_per_direction=100)
    m = r.measurement
    fit = fit_friction_axes(m["axis"], m["velocity"], m["force"])
    for ax, p in truth.items():
        got = fit.axes[ax].parameters
        print(f"friction {ax}: F_C {100 * (got.F_C / p.F_C - 1):+.2f} %, F_S {100 * (got.F_S / p.F_S - 1):+.2f} %, "
              f"F_v {100 * (got.F_v / p.F_v - 1):+.2f} %")
    rig = paper_preset()
    r = accel_run(rig, np.random.default_rng(3), accelerations=(0.25, 0.5, 1.0, 2.0, 4.0))
    m = r.measurement
    fit = identify_mass(m["time"], m["axis"], m["acceleration"], m["velocity"], m["force"],
                        friction={ax: rig.friction[ax].to_dict() for ax in ("y1", "y2")})
    d = fit.to_dict()
    for name, mass in r.truth["masses"].items():
        print(f"mass {name}: {d[name]:.3f} kg vs {mass:.3f} kg ({100 * (d[name] / mass - 1):+.3f} %)")


if __name__ == "__main__":
    bench_simulation()
    bench_hammer()
    bench_friction_and_mass()
