"""Friction identification (eq. 20): accuracy goals of issue 4 on synthesised steady-state
points, plateau extraction, identifiability warnings, the real friction files, bad input."""

import csv
import json

import numpy as np
import pytest

from ddfs.science.friction_model import StribeckParameters, friction_force
from ddfs.science.identification.friction import (
    extract_plateaus,
    fit_friction,
    fit_friction_axes,
    velocity_from_position,
)
from tests.real_data import real_file
from tests.tolerances import (ROUND_OFF_RTOL, FRICTION_CI_COVERAGE_MIN, FRICTION_COULOMB_STATIC_RTOL, FRICTION_DELTA_RTOL,
                              FRICTION_DERIVATIVE_RTOL, FRICTION_DRIFTING_PLATEAU_VELOCITY_RTOL,
                              FRICTION_PLATEAU_FORCE_RTOL, FRICTION_PLATEAU_VELOCITY_RTOL,
                              FRICTION_REAL_ROBUST_SCALE_FRACTION, FRICTION_STRIBECK_VELOCITY_RTOL,
                              FRICTION_VISCOUS_RTOL)

MM_PER_MIN = 1e-3 / 60.0
# Paper Table 1, axis y1 and y2, converted to SI (v_s in mm/min -> m/s).
TABLE1_Y1 = StribeckParameters(F_C=30.2017, F_S=117.7352, v_s=73.2533 * MM_PER_MIN, F_v=0.0052)
TABLE1_Y2 = StribeckParameters(F_C=26.8520, F_S=102.1365, v_s=109.3258 * MM_PER_MIN, F_v=0.0060)
# Table 1's F_v (0.0052 N s/m) adds 1.3 mN at 0.25 m/s to a 30 N force: far below 1 % noise, so
# no data can recover it to 10 %. The F_v goal is checked on a realistic ball-screw viscous
# coefficient instead, 120 N s/m (30 N at 0.25 m/s, the size of the Coulomb level).
REALISTIC_F_V = 120.0


def steady_points(params, rng, *, v_min=2e-4, v_max=0.25, n=30, noise=0.01, both_signs=True):
    """Steady-state points over the issue's 0.2 mm/s ... 0.25 m/s with relative force noise."""
    speed = np.geomspace(v_min, v_max, n)
    v = np.concatenate((speed, -speed)) if both_signs else speed
    f = params.force(v)
    return v, f * (1.0 + noise * rng.standard_normal(f.shape))


def assert_recovers(fit, truth, *, viscous=True):
    p = fit.parameters
    assert p.F_C == pytest.approx(truth.F_C, rel=FRICTION_COULOMB_STATIC_RTOL)
    assert p.F_S == pytest.approx(truth.F_S, rel=FRICTION_COULOMB_STATIC_RTOL)
    assert p.v_s == pytest.approx(truth.v_s, rel=FRICTION_STRIBECK_VELOCITY_RTOL)
    if viscous:
        assert p.F_v == pytest.approx(truth.F_v, rel=FRICTION_VISCOUS_RTOL)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_accuracy_goal_realistic_viscous(seed):
    truth = StribeckParameters(**{**TABLE1_Y1.to_dict(), "F_v": REALISTIC_F_V})
    v, f = steady_points(truth, np.random.default_rng(seed))
    fit = fit_friction(v, f)
    assert_recovers(fit, truth)
    assert fit.warnings == ()
    # The 95 % intervals are honest: they contain the truth.
    for name in ("F_C", "F_S", "v_s", "F_v"):
        low, high = fit.ci95[name]
        assert low <= getattr(truth, name) <= high, name


def test_accuracy_goal_table1_values_and_tiny_viscous_is_flagged():
    rng = np.random.default_rng(7)
    for truth in (TABLE1_Y1, TABLE1_Y2):
        v, f = steady_points(truth, rng)
        fit = fit_friction(v, f)
        assert_recovers(fit, truth, viscous=False)
        # F_v = 0.0052 N s/m is invisible under 1 % noise, and the fit says so.
        assert any(w.startswith("F_v") for w in fit.warnings)


def test_delta_free_recovers_delta():
    truth = StribeckParameters(F_C=30.2017, F_S=117.7352, v_s=73.2533 * MM_PER_MIN, delta=1.4, F_v=REALISTIC_F_V)
    v, f = steady_points(truth, np.random.default_rng(3), n=40)
    fit = fit_friction(v, f, delta="free")
    assert fit.parameters.delta == pytest.approx(truth.delta, rel=FRICTION_DELTA_RTOL)
    assert_recovers(fit, truth)
    assert "delta" not in fit.fixed and np.isfinite(fit.stderr["delta"])
    fixed = fit_friction(v, f, delta=1.4)
    assert fixed.parameters.delta == 1.4 and fixed.to_dict()["stderr"]["delta"] is None


def test_asymmetric_fit_separates_directions():
    rng = np.random.default_rng(4)
    pos = StribeckParameters(F_C=30.0, F_S=110.0, v_s=1.2e-3, F_v=REALISTIC_F_V)
    neg = StribeckParameters(F_C=24.0, F_S=90.0, v_s=1.8e-3, F_v=90.0)
    speed = np.geomspace(2e-4, 0.25, 30)
    v = np.concatenate((speed, -speed))
    f = np.concatenate((pos.force(speed), neg.force(-speed)))
    f *= 1.0 + 0.01 * rng.standard_normal(f.shape)
    fit = fit_friction(v, f, asymmetric=True)
    assert fit.asymmetric and fit.direction == "positive" and fit.negative.direction == "negative"
    assert_recovers(fit, pos)
    assert_recovers(fit.negative, neg)
    out = json.loads(json.dumps(fit.to_dict()))
    assert out["asymmetric"] is True
    assert out["F_C"] == pytest.approx(fit.parameters.F_C, rel=ROUND_OFF_RTOL)
    assert out["negative"]["F_C"] == pytest.approx(fit.negative.parameters.F_C, rel=ROUND_OFF_RTOL)
    np.testing.assert_allclose(fit.force(-speed), neg.force(-speed), rtol=FRICTION_COULOMB_STATIC_RTOL)


def test_asymmetric_fit_without_negative_velocities_warns():
    v, f = steady_points(TABLE1_Y1, np.random.default_rng(5), both_signs=False)
    fit = fit_friction(v, f, asymmetric=True)
    assert not fit.asymmetric
    assert any("no negative velocities" in w for w in fit.warnings)


def test_stribeck_velocity_below_slowest_run_is_flagged():
    # v_s = 0.05 mm/s but the runs start at 5 mm/s (the paper's lower limit): the dip is unseen.
    # The check is an F-test at 5 %, so about one data set in twenty shows a "significant" spurious
    # dip; over ten noise draws the warning must fire in at least eight.
    truth = StribeckParameters(F_C=30.0, F_S=110.0, v_s=5e-5, F_v=REALISTIC_F_V)
    flagged = 0
    for seed in range(10):
        v, f = steady_points(truth, np.random.default_rng(100 + seed), v_min=5e-3, v_max=14.0 / 60.0)
        fit = fit_friction(v, f)
        if any("F_S and v_s are not identifiable" in w for w in fit.warnings):
            flagged += 1
            assert fit.to_dict()["stderr"]["F_S"] is None
            # What the data do determine is still right.
            assert fit.parameters.F_C == pytest.approx(truth.F_C, rel=FRICTION_COULOMB_STATIC_RTOL)
            assert fit.parameters.F_v == pytest.approx(truth.F_v, rel=FRICTION_VISCOUS_RTOL)
    assert flagged >= 8


def test_too_few_points_warn_and_fewer_than_parameters_raise():
    v, f = steady_points(TABLE1_Y1, np.random.default_rng(8), n=5, both_signs=False)
    fit = fit_friction(v, f)
    assert any("only 5 points" in w for w in fit.warnings)
    with pytest.raises(ValueError, match="cannot determine"):
        fit_friction(v[:3], f[:3])


def test_axes_result_shape():
    rng = np.random.default_rng(9)
    v1, f1 = steady_points(TABLE1_Y1, rng)
    v2, f2 = steady_points(TABLE1_Y2, rng)
    axis = np.concatenate((np.full(v1.size, 1.0), np.full(v2.size, 2.0)))
    fit = fit_friction_axes(axis, np.concatenate((v1, v2)), np.concatenate((f1, f2)))
    out = json.loads(json.dumps(fit.to_dict()))
    assert set(out["axes"]) == {"y1", "y2"}
    for name, truth in (("y1", TABLE1_Y1), ("y2", TABLE1_Y2)):
        entry = out["axes"][name]
        for key in ("F_C", "F_S", "v_s", "delta", "F_v", "rmse", "stderr", "ci95", "n_points", "warnings"):
            assert key in entry
        assert set(entry["stderr"]) == {"F_C", "F_S", "v_s", "delta", "F_v"}
        assert entry["F_C"] == pytest.approx(truth.F_C, rel=FRICTION_COULOMB_STATIC_RTOL)
        assert entry["n_points"] == 60


def synthesised_raw_run(rng, speeds, *, rate=1000.0, hold=1.5, ramp=0.2, params=TABLE1_Y1):
    """Trapezoidal runs: ramp to each speed, hold, ramp down, rest; force = friction + inertia
    + 1 % noise, with a decaying controller overshoot at the start of each hold."""
    t_list, v_list = [], []
    t0 = 0.0
    for speed in speeds:
        for duration, shape in ((ramp, "up"), (hold, "hold"), (ramp, "down"), (0.3, "rest")):
            tt = np.arange(0.0, duration, 1.0 / rate)
            level = {"up": speed * tt / ramp, "hold": np.full(tt.size, speed),
                     "down": speed * (1.0 - tt / ramp), "rest": np.zeros(tt.size)}[shape]
            t_list.append(t0 + tt)
            v_list.append(level)
            t0 += duration
    t, v = np.concatenate(t_list), np.concatenate(v_list)
    a = np.gradient(v, t)
    f = params.force(v) + 50.0 * a
    f *= 1.0 + 0.01 * rng.standard_normal(f.shape)
    v_meas = v * (1.0 + 0.002 * rng.standard_normal(v.shape))
    return t, v_meas, f


def test_plateau_extraction_on_synthesised_raw_run():
    rng = np.random.default_rng(10)
    speeds = np.array([5e-3, 2e-2, -5e-3, 0.1, -0.1, 14.0 / 60.0, -14.0 / 60.0])
    t, v, f = synthesised_raw_run(rng, speeds)
    plateaus = extract_plateaus(t, v, f)
    assert len(plateaus) == speeds.size
    order = np.argsort(plateaus.t_start)
    np.testing.assert_allclose(plateaus.velocity[order], speeds, rtol=FRICTION_PLATEAU_VELOCITY_RTOL)
    expected = TABLE1_Y1.force(plateaus.velocity)
    np.testing.assert_allclose(plateaus.force, expected, rtol=FRICTION_PLATEAU_FORCE_RTOL)
    assert np.all(plateaus.n_samples > 1000)  # most of each 1.5 s hold at 1 kHz
    assert np.all(plateaus.force_std > 0)
    json.dumps(plateaus.to_dict())


def test_velocity_from_position_exact_on_quadratic_uniform_and_not():
    t_uniform = np.arange(0.0, 1.0, 0.005)
    t_gappy = np.sort(np.concatenate((t_uniform[::2], t_uniform[1::7] + 0.001)))
    for t in (t_uniform, t_gappy):
        x = 0.3 * t**2 - 0.02 * t + 1.0
        np.testing.assert_allclose(velocity_from_position(t, x), 0.6 * t - 0.02, rtol=0,
                                   atol=FRICTION_DERIVATIVE_RTOL)


# ---- the real files ----------------------------------------------------------------------


def read_columns(path, delimiter):
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle, delimiter=delimiter))
    return rows[0], np.array(rows[1:], dtype=np.float64)


def test_real_file_1_sinusoidal_sweep():
    header, data = read_columns(real_file("friction/test_data_1.csv"), ",")
    assert header == ["Time", "Velocity", "Normal", "Friction"] and data.shape == (433, 4)
    # Velocity sweeps +-1.5 (m/s taken as SI); friction lags each reversal (pre-sliding), which
    # the fit drops (force against the motion) or down-weights (robust loss).
    velocity, friction = data[:, 1], data[:, 3]
    fit = fit_friction(velocity, friction)
    p = fit.parameters
    assert p.F_C > 0 and (p.F_S >= p.F_C or fit.warnings)
    assert all(np.isfinite(fit.stderr[k]) for k in ("F_C", "F_S", "v_s"))
    sliding = np.abs(velocity) > 0.5  # the Coulomb regime, no lag
    residual = np.sign(velocity[sliding]) * friction[sliding] - fit.force(np.abs(velocity[sliding]))
    assert np.median(np.abs(residual)) < FRICTION_REAL_ROBUST_SCALE_FRACTION * p.F_C
    assert fit.rmse < 0.5 * np.max(np.abs(friction))


def test_real_file_2_tribometer_from_position():
    header, data = read_columns(real_file("friction/test_data_2.txt"), "\t")
    assert header[2] == "Position [mm]" and data.shape == (42579, 4)
    t, position, friction = data[:, 0], data[:, 2] * 1e-3, data[:, 3] * 1e-6
    velocity = velocity_from_position(t, position)
    # The tribometer logs the friction acting on the moving sample, opposite to our convention
    # (the force the drive supplies, same sign as v): the fit refuses the raw sign.
    with pytest.raises(ValueError, match="sign convention"):
        fit_friction(velocity[np.abs(velocity) > 1e-4], friction[np.abs(velocity) > 1e-4])
    drive_force = -friction
    # Strokes of 1 s at about 0.2 mm/s whose speed drifts by 25 % within a stroke and whose
    # friction wanders +-5 % while sliding: the plateau tolerances are set for that run (the
    # defaults are for servo-held constant velocity and reject these strokes as ramps).
    plateaus = extract_plateaus(t, velocity, drive_force, rel_tolerance=0.6, force_rel_tolerance=0.1)
    assert len(plateaus) >= 20 and np.any(plateaus.velocity > 0) and np.any(plateaus.velocity < 0)
    np.testing.assert_allclose(np.abs(plateaus.velocity), 2.5e-4, rtol=FRICTION_DRIFTING_PLATEAU_VELOCITY_RTOL)
    fit = fit_friction(plateaus.velocity, plateaus.force, asymmetric=True)
    # One speed only: the fit reduces to Coulomb levels per direction and says so.
    for side in (fit, fit.negative):
        p = side.parameters
        assert p.F_C > 0 and np.isfinite(side.stderr["F_C"])
        assert any("only a Coulomb level" in w for w in side.warnings)
        assert side.to_dict()["stderr"]["v_s"] is None
        assert side.rmse < FRICTION_REAL_ROBUST_SCALE_FRACTION * p.F_C
        # about 2.3 N on a 5 N normal load: a friction coefficient near 0.46
        assert 0.3 < p.F_C / 5.0 < 0.6
    json.dumps(fit.to_dict())


# ---- bad input ---------------------------------------------------------------------------


def test_bad_input_raises_clear_value_errors():
    v, f = steady_points(TABLE1_Y1, np.random.default_rng(11))
    with pytest.raises(ValueError, match="same length"):
        fit_friction(v, f[:-1])
    with pytest.raises(ValueError, match="NaN"):
        fit_friction(np.where(v > 0.1, np.nan, v), f)
    with pytest.raises(ValueError, match="delta"):
        fit_friction(v, f, delta="fixed")
    with pytest.raises(ValueError, match="loss"):
        fit_friction(v, f, loss="l2")
    axis = np.ones_like(v)
    with pytest.raises(ValueError, match="no data for axis 'y2'"):
        fit_friction_axes(axis, v, f)
    with pytest.raises(ValueError, match="codes"):
        fit_friction_axes(np.full_like(v, 3.0), v, f)
    with pytest.raises(ValueError, match="increasing"):
        extract_plateaus(v, v, f)


def test_95_percent_intervals_cover_the_truth_with_the_right_noise_model():
    """With force-proportional noise and matching weights, the intervals are honest: over 40
    fixed noise draws each parameter's 95 % interval holds the truth at least 85 % of the time
    (binomial: 95 % expected, 85 % is more than 2.5 standard deviations below)."""
    truth = StribeckParameters(F_C=30.2017, F_S=117.7352, v_s=73.2533e-3 / 60, F_v=120.0)
    speeds = np.geomspace(2e-4, 0.25, 30)
    v = np.concatenate([speeds, -speeds])
    hits = dict.fromkeys(("F_C", "F_S", "v_s", "F_v"), 0)
    draws = 40
    for seed in range(draws):
        f = friction_force(v, truth) * (1 + 0.01 * np.random.default_rng(seed).normal(size=v.size))
        ci = fit_friction(v, f, sigma=np.abs(f), loss="linear").to_dict()["ci95"]
        for name in hits:
            lo, hi = ci[name]
            hits[name] += lo is not None and lo <= getattr(truth, name) <= hi
    assert all(n / draws >= FRICTION_CI_COVERAGE_MIN for n in hits.values()), hits
