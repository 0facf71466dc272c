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
