"""NCCSMC's Table 7 against Table 2's motor damping (docs/paper-notes.md, section 19)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ddfs.science import control
from ddfs.science.comparison.paper_evidence import nccsmc_damping_evidence, reflected_damping
from ddfs.science.control.studies import fixed_gains
from ddfs.science.presets import paper_preset
from tests.tolerances import FEW_ULP_RTOL, ROUND_OFF_RTOL


def test_a_rotor_damping_reflects_through_the_screw_as_its_power_balance_says():
    # the power B w^2 of a rotor turning at w = 2 pi v / lead is the power c v^2 of a force c v on the axis
    B, lead, v = 2.3e-4, 0.005, 0.1
    w = 2 * np.pi * v / lead
    assert reflected_damping(B, lead) * v**2 == pytest.approx(B * w**2, rel=FEW_ULP_RTOL)


def test_the_evidence_runs_nccsmc_with_the_printed_equal_and_exchanged_damping():
    p = paper_preset()
    ev = nccsmc_damping_evidence(p)
    printed, mean, exchanged = ev["rows"]
    b1, b2 = p.motors["y1"].B, p.motors["y2"].B
    assert (printed["B_y1"], printed["B_y2"], exchanged["B_y1"], exchanged["B_y2"]) == (b1, b2, b2, b1)
    assert mean["B_y1"] == mean["B_y2"] and mean["B_y1"] + mean["B_y2"] == pytest.approx(b1 + b2, rel=FEW_ULP_RTOL)
    # the printed row is the study's own NCCSMC run of Table 7 (an independent call of the simulator)
    m = control.run(p.with_changes(X_g=0.0, Z_g=0.0), controller="nccsmc", gains=fixed_gains("nccsmc", p),
                    trajectory=control.sinusoid(amplitude_m=0.1, peak_velocity=0.1)).metrics()
    assert printed["nccsmc"]["sync_avg_um"] == pytest.approx(m["sync_avg"] * 1e6, rel=ROUND_OFF_RTOL)
    # the same run with the two motors equal: the rig the runs were given, nothing else changed
    equal = p.with_changes(motors={a: dataclasses.replace(p.motors[a], B=mean["B_y1"]) for a in ("y1", "y2")}, X_g=0.0, Z_g=0.0)
    m_equal = control.run(equal, controller="nccsmc", gains=fixed_gains("nccsmc", p),
                          trajectory=control.sinusoid(amplitude_m=0.1, peak_velocity=0.1)).metrics()
    assert mean["nccsmc"]["sync_avg_um"] == pytest.approx(m_equal["sync_avg"] * 1e6, rel=ROUND_OFF_RTOL)
    assert ev["share"] == pytest.approx(1 - m_equal["sync_avg"] / m["sync_avg"], rel=ROUND_OFF_RTOL)
    assert f"{printed['nccsmc']['sync_max_um']:.3g}" in ev["sentence"] and f"{mean['nccsmc']['sync_avg_um']:.3g}" in ev["sentence"]


def test_the_synchronous_compliance_is_the_linear_loops_steady_response_to_a_differential_force():
    """Driven at 10 Hz by F2 - F1 = cos(omega t) N, the linearised loop stepped in time settles to
    the amplitude of y2 - y1 that the frequency solve gives (lock-in over whole periods after
    20 s, the slowest pole ~0.9 s)."""
    from ddfs.science.comparison import paper_evidence
    from ddfs.science.control.controllers import design
    from ddfs.science.control.plant import CONTROL_PERIOD_S, build_plant
    from ddfs.science.control.simulation import closed_loop_matrix
    from tests.tolerances import CONTROL_LTI_RTOL

    p = paper_preset()
    f, dt = 10.0, CONTROL_PERIOD_S
    plant = build_plant(p, friction=False)
    A = closed_loop_matrix(plant, design("pid", p, fixed_gains("pid", p), dt=dt))
    n, n_x = A.shape[0], plant.Ad.shape[0]
    B = np.zeros(n)
    B[:n_x] = plant.Bd[:, :2] @ np.diag(1.0 / plant.force_per_amp) @ np.array([-0.5, 0.5])
    S = plant.state_sensor_matrix
    C = np.zeros(n)
    C[:S.shape[1]] = S[3] - S[2]
    steps, period = int(round(20.0 / dt)), int(round(1.0 / (f * dt)))
    x, y = np.zeros(n), np.empty(steps)
    for k in range(steps):
        y[k] = C @ x
        x = A @ x + B * np.cos(2 * np.pi * f * k * dt)
    tail = np.arange(steps - 10 * period, steps)
    phasor = 2 * np.mean(y[tail] * np.exp(-2j * np.pi * f * tail * dt))
    assert paper_evidence.synchronous_compliance(p, [f])[0] == pytest.approx(abs(phasor), rel=CONTROL_LTI_RTOL)


def test_the_compliance_evidence_states_its_own_numbers():
    from ddfs.science.comparison.paper_evidence import pid_compliance_evidence

    ev = pid_compliance_evidence(paper_preset())
    values = [r[k] for r in ev["rows"] for k in ("at_f0_nm_per_n", "band_max_nm_per_n")]
    assert len(ev["rows"]) == 6 and f"{min(values):.0f}-{max(values):.0f} nm/N" in ev["sentence"]
    low, high = ev["needed_force_n"]
    assert low == pytest.approx(3.6e3 / max(values), rel=ROUND_OFF_RTOL) and high == pytest.approx(3.6e3 / min(values), rel=ROUND_OFF_RTOL)
