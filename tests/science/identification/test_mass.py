"""Mass identification (eq. 21) on synthesised constant-acceleration cycles with friction."""

import json

import numpy as np
import pytest

from ddfs.science.friction_model import StribeckParameters
from ddfs.science.identification.friction import fit_friction_axes
from ddfs.science.identification.mass import identify_mass, implied_nut_masses
from ddfs.science.presets import paper_preset
from ddfs.science.virtual_bench import accel_run
from tests.tolerances import MASS_IDENTITY_RTOL, MASS_OFFSET_STDERRS, MASS_RTOL, PRINTED_1DP_ABS

MM_PER_MIN = 1e-3 / 60.0
FRICTION = {
    "y1": StribeckParameters(F_C=30.2017, F_S=117.7352, v_s=73.2533 * MM_PER_MIN, F_v=120.0),
    "y2": StribeckParameters(F_C=26.8520, F_S=102.1365, v_s=109.3258 * MM_PER_MIN, F_v=90.0),
}
# Paper Table 1 masses per axis are 7.53 / 7.61 kg; the drive moves its share of the 510 kg stage
# too, so test with a realistic axis mass as well as the table's.
MASSES = {"y1": 7.53, "y2": 262.6}


def cycles(mass, friction, rng, *, rate=2000.0, accel=1.0, v_max=0.1, n_cycles=3):
    """Trapezoidal back-and-forth cycles: accelerate, cruise, decelerate, dwell, reverse."""
    ramp = v_max / accel
    seq = []
    for _ in range(n_cycles):
        for sign in (1.0, -1.0):
            seq += [(ramp, sign * accel), (0.3, 0.0), (ramp, -sign * accel), (0.1, 0.0)]
    a = np.concatenate([np.full(int(round(d * rate)), level) for d, level in seq])
    t = np.arange(a.size) / rate
    v = np.cumsum(a) / rate
    f = mass * a + friction.force(v)
    force_noise = 0.01 * np.max(np.abs(f))
    return (t, a + 0.02 * accel * rng.standard_normal(a.size), v,
            f + force_noise * rng.standard_normal(a.size))


def stacked(rng):
    cols = []
    for code, name in ((1.0, "y1"), (2.0, "y2")):
        t, a, v, f = cycles(MASSES[name], FRICTION[name], rng)
        cols.append((t, np.full(t.size, code), a, v, f))
    return [np.concatenate(c) for c in zip(*cols)]


def test_mass_recovered_with_rig_friction_dict():
    rng = np.random.default_rng(0)
    t, axis, a, v, f = stacked(rng)
    rig_friction = {name: p.to_dict() for name, p in FRICTION.items()}
    fit = identify_mass(t, axis, a, v, f, friction=rig_friction)
    out = json.loads(json.dumps(fit.to_dict()))
    assert out["m_y1"] == pytest.approx(MASSES["y1"], rel=MASS_RTOL)
    assert out["m_y2"] == pytest.approx(MASSES["y2"], rel=MASS_RTOL)
    assert set(out["stderr"]) == {"m_y1", "m_y2"}
    for name in ("y1", "y2"):
        detail = fit.axes[name]
        assert detail.n_phases == 12  # 3 cycles x 2 directions x (accelerate, decelerate)
        low, high = detail.ci95
        assert low <= MASSES[name] <= high
        assert out["n_samples"][name] > 0 and out["rmse"][name] > 0


def test_implied_nut_mass_takes_the_reflected_rotor_and_the_x_g_of_the_test():
    # the paper preset (rotor inertia reflected onto the nut DOFs) tested with the slide off centre
    tested = paper_preset().with_changes(X_g=0.2)
    record = accel_run(tested, np.random.default_rng(4))
    m = record.measurement
    fit = identify_mass(m["time"], m["axis"], m["acceleration"], m["velocity"], m["force"],
                        friction={ax: p.to_dict() for ax, p in tested.friction.items()}).to_dict()
    equivalent = tested.drive_masses()
    assert equivalent["y1"] == pytest.approx(263.7 + 7.53 + 510.0 * 0.6 / 0.8, abs=2 * PRINTED_1DP_ABS)
    for axis in ("y1", "y2"):
        assert fit[f"m_{axis}"] == pytest.approx(equivalent[axis], rel=MASS_RTOL)
    rig = paper_preset()  # the stored rig sits at X_g = 0; the test's X_g is 0.2 m
    implied = implied_nut_masses(fit, stage_share=rig.stage_shares(0.2),
                                 reflected={ax: rig.reflected_mass(ax) for ax in ("y1", "y2")})
    for axis, nut in (("y1", 7.53), ("y2", 7.61)):  # Table 1's nut masses
        # m_eq = m_r + m_y + share (eq. 14, 21): the nut's error is m_eq's error, kg for kg, and
        # nothing else (a wrong share, reflected mass or sign would add to it)
        assert implied[f"m_{axis}"] - nut == pytest.approx(fit[f"m_{axis}"] - equivalent[axis], abs=MASS_IDENTITY_RTOL * equivalent[axis])
    # with the rig's X_g instead of the test's, the stage share is off by m_s X_g / L = 127.5 kg
    wrong = implied_nut_masses(fit, stage_share=rig.stage_shares(), reflected={"y1": rig.reflected_mass("y1"), "y2": 0.0})
    assert abs(wrong["m_y1"] - 7.53) > 100.0
    assert implied_nut_masses({"m_y1": None, "m_y2": 300.0}, stage_share={"y1": 1.0, "y2": 1.0},
                              reflected={"y1": 0.0, "y2": 0.0}) == {"m_y1": None, "m_y2": 299.0}


def test_mass_with_fitted_friction_and_offset():
    rng = np.random.default_rng(1)
    t, axis, a, v, f = stacked(rng)
    speed = np.geomspace(2e-4, 0.25, 30)
    vel = np.concatenate((speed, -speed))
    pts_axis = np.concatenate((np.ones(vel.size), np.full(vel.size, 2.0)))
    pts_force = np.concatenate([FRICTION[n].force(vel) for n in ("y1", "y2")])
    pts_force *= 1.0 + 0.01 * rng.standard_normal(pts_force.size)
    friction = fit_friction_axes(pts_axis, np.concatenate((vel, vel)), pts_force)
    fit = identify_mass(t, axis, a, v, f + 5.0, friction=friction, fit_offset=True)
    for name in ("y1", "y2"):
        axis_fit = fit.axes[name]
        assert axis_fit.mass == pytest.approx(MASSES[name], rel=MASS_RTOL)
        # the offset of a least squares line through balanced +-a phases: its standard error
        # is the residual scale over sqrt(n) (0.024 N on y1, 0.13 N on y2 here)
        offset_stderr = axis_fit.rmse / np.sqrt(axis_fit.n_samples)
        assert axis_fit.offset == pytest.approx(5.0, abs=MASS_OFFSET_STDERRS * offset_stderr)


def test_ignoring_friction_shows_in_the_phase_spread():
    # Accelerating and braking phases of a symmetric cycle see the same friction with opposite
    # acceleration, so friction largely cancels in the pooled mass; it does not cancel per phase,
    # and the between-phase spread exposes a missing friction model.
    rng = np.random.default_rng(2)
    t, axis, a, v, f = stacked(rng)
    zero = {n: {"F_C": 0.0, "F_S": 0.0, "v_s": 1.0, "F_v": 0.0} for n in ("y1", "y2")}
    without = identify_mass(t, axis, a, v, f, friction=zero).axes["y1"]
    with_friction = identify_mass(t, axis, a, v, f, friction=FRICTION).axes["y1"]
    assert without.stderr_between_phases > 10.0 * with_friction.stderr_between_phases
    assert np.ptp(with_friction.phase_masses) < MASS_RTOL * 5 * MASSES["y1"]


def test_bad_input():
    rng = np.random.default_rng(3)
    t, axis, a, v, f = stacked(rng)
    friction = {name: p for name, p in FRICTION.items()}
    with pytest.raises(ValueError, match="same length"):
        identify_mass(t, axis, a, v[:-1], f, friction=friction)
    with pytest.raises(ValueError, match="NaN"):
        identify_mass(t, axis, np.where(a > 0.5, np.nan, a), v, f, friction=friction)
    with pytest.raises(ValueError, match="no data for axis 'y2'"):
        keep = axis == 1.0
        identify_mass(t[keep], axis[keep], a[keep], v[keep], f[keep], friction=friction)
    with pytest.raises(ValueError, match="lack axis 'y2'"):
        identify_mass(t, axis, a, v, f, friction={"y1": FRICTION["y1"]})
    with pytest.raises(ValueError, match="constant-acceleration"):
        keep = axis == 1.0
        identify_mass(t[keep], axis[keep], np.zeros(keep.sum()), v[keep], f[keep],
                      friction=friction, axes=("y1",))
