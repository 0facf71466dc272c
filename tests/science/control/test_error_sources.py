"""The bench's error sources the model lacks (issue 25), as options of a closed-loop run: lead
errors on the encoders, the position loop closed on encoders or scales, the guideway's pitch
(eq. 33), and a design model off from the plant. Oracles: the static equilibrium of the stage
on its screws and guides, solved here from the rig's fields; Newton's analytic pitch of a tilted
rail; and the plain-NumPy twin of the compiled loop."""

import dataclasses

import numpy as np
import pytest

from ddfs.science import control
from ddfs.science.control.error_sources import ErrorSources, GuidewayPitch, LeadError
from ddfs.science.control.plant import SensorModel
from ddfs.science.comparison.paper_tables import half_unit
from ddfs.science.control.studies import GAIN_DESIGN_POINT, fixed_gains, pitch_grid
from tests.science.control.oracle import reference_run
from tests.tolerances import ROUND_OFF_RTOL, CONTROL_ORACLE_RTOL, CONTROL_STATIC_RTOL

DT = control.CONTROL_PERIOD_S
ALL = ErrorSources(lead=(LeadError(cumulative_um_per_m=40.0, periodic_um=3.0),
                         LeadError(cumulative_um_per_m=-25.0, periodic_um=2.0, wavelength_m=0.0049, phase_rad=1.0)),
                   feedback="encoders",
                   guideway_pitch=GuidewayPitch(offset_urad=18.5, slope_urad_per_m=30.0, periodic_urad=2.0, wavelength_m=0.05),
                   design_friction=(0.3, -0.3), design_stiffness=-0.1)


def _close(a, b, rtol):
    scale = max(float(np.max(np.abs(b))), 1e-300)
    return float(np.max(np.abs(a - b))) / scale <= rtol


@pytest.mark.parametrize("name", list(control.CONTROLLERS))
def test_compiled_loop_with_every_error_source_equals_the_numpy_twin(rig, name):
    plant_rig = rig.with_changes(X_g=0.1, Z_g=0.15)
    # the sliding-mode defaults are set for the scales: on the encoders their linearised loops are
    # unstable (spectral radius 1.013 nccsmc, 1.004 ccsmc), so they read the scales here
    errors = ALL if name not in ("nccsmc", "ccsmc") else dataclasses.replace(ALL, feedback="scales")
    plant = control.build_plant(plant_rig, current_time_constant_s=2e-4, errors=errors,
                                sensors=SensorModel(quantise=True, noise_std=(1e-8, 1e-8, 5e-8, 5e-8, 1e-7)))
    law = control.design(name, errors.design_rig(plant_rig), {"theta_gx_source": "interferometer"} if name == "ccsmc" else None,
                         dt=DT)
    traj = control.sinusoid(duration_s=0.3)
    res = control.simulate(plant, law, traj, rng=np.random.default_rng(5))
    X, F, I, S, done = reference_run(plant, law, traj, rng=np.random.default_rng(5))
    assert done == traj.n_steps
    for got, want in ((res.state, X), (res.force, F), (res.sliding, S)):
        if want.size:
            assert _close(got, want, CONTROL_ORACLE_RTOL)


def _static_sync(rig, p1, p2):
    """s2 - s1 of the stage at rest on nuts held at p1, p2 (X_g = Z_g = 0, equal screws k): the
    screws and the guides' yaw stiffness a^2 k_bx share the twist, theta = k l (p2 - p1) /
    (2 k l^2 + a^2 k_bx), l = L / 2, and the scales at the screw lines read y -/+ l theta."""
    k, l = rig.k_e1, rig.L / 2
    theta = k * l * (p2 - p1) / (2 * k * l**2 + rig.a**2 * rig.k_bx)
    return 2 * l * theta


def _nut_where_the_encoder_reads(y_ref, lead_error, lead):
    """The nut position p whose encoder reading p - e(p) is y_ref (fixed point; e is micrometres)."""
    p = y_ref
    for _ in range(50):
        p = y_ref + lead_error.at(p, lead)
    return p


@pytest.mark.parametrize("feedback", ["encoders", "scales"])
def test_lead_errors_give_the_kinematic_synchronous_error_under_encoder_feedback(rig, feedback):
    r = rig.with_changes(X_g=0.0, Z_g=0.0, k_e2=rig.k_e1)
    lead = (LeadError(cumulative_um_per_m=40.0, periodic_um=3.0), LeadError(cumulative_um_per_m=-20.0))
    errors = ErrorSources(lead=lead, feedback=feedback)
    # the P-PI loops hold the twist against the guides through their integrators, which settle
    # with a time constant of about 0.9 s on the paper rig (K_p K_i m / k): a long dwell
    traj = control.point_to_point(distance_m=0.2, v_max=0.1, a_max=1.0, dwell_s=16.0)
    res = control.run(r, controller="pid", trajectory=traj, errors=errors, plant_options={"friction": False})
    end = float(traj.position[0, -1])
    if feedback == "encoders":
        p1, p2 = (_nut_where_the_encoder_reads(end, e, r.lead) for e in lead)
        expected = _static_sync(r, p1, p2)
        assert abs(expected) > 5e-6  # micrometres: (40 + 20) um/m over 0.2 m and a 3 um wave, less the guides' share
        assert res.sync_error[-1] == pytest.approx(expected, rel=CONTROL_STATIC_RTOL)
    else:  # the scales see the stage: the loop takes the kinematic error out
        assert abs(res.sync_error[-1]) < CONTROL_STATIC_RTOL * 1e-5
    # without lead errors the same run ends synchronous
    clean = control.run(r, controller="pid", trajectory=traj, errors=ErrorSources(feedback=feedback),
                        plant_options={"friction": False})
    assert abs(clean.sync_error[-1]) < CONTROL_STATIC_RTOL * 1e-5


def test_guideway_pitch_is_what_the_interferometer_adds_at_zero_height(rig):
    # at Z_g = 0 the drives do not pitch the stage (eq. 3): the whole pitch error is the rail's
    guide = GuidewayPitch(offset_urad=18.5, slope_urad_per_m=30.0)
    traj = control.point_to_point(distance_m=0.2, v_max=0.1, a_max=1.0)
    res = control.run(rig.with_changes(Z_g=0.0), controller="pid", trajectory=traj,
                      errors=ErrorSources(guideway_pitch=guide))
    assert np.max(np.abs(res.theta_gx_dynamic)) == 0.0
    y_end = 0.5 * (res.scales[0, -1] + res.scales[1, -1])
    assert res.metrics()["pitch_max"] == pytest.approx(1e-6 * (18.5 + 30.0 * y_end), rel=CONTROL_STATIC_RTOL)
    # Table 5's 1.06e-3 deg at Z_g = 0 is an angle of 18.5 urad
    assert abs(np.degrees(18.5e-6) - 1.06e-3) <= half_unit(1.06e-3)  # within the rounding of the printed digits


def test_a_design_model_off_from_the_plant_changes_ccsmc_and_not_the_plant(rig):
    r = rig.with_changes(X_g=0.1)
    traj = control.sinusoid(duration_s=1.0)
    # (a model 20 % stiffer than the plant makes eq. 26's +K Y cancel more spring than there is: the
    # linearised CCSMC loop on the paper rig is then unstable, spectral radius 1.001)
    off = ErrorSources(design_friction=(0.3, -0.3), design_stiffness=-0.2)
    nominal = control.build_plant(r)
    mismatched = control.build_plant(r, errors=off)
    for a, b in ((nominal.Ad, mismatched.Ad), (nominal.Bd, mismatched.Bd), (nominal.friction.F_C, mismatched.friction.F_C)):
        assert np.array_equal(a, b)
    design = off.design_rig(r)
    assert design.friction["y1"].F_C == pytest.approx(1.3 * r.friction["y1"].F_C, rel=ROUND_OFF_RTOL)
    assert design.friction["y2"].F_S == pytest.approx(0.7 * r.friction["y2"].F_S, rel=ROUND_OFF_RTOL)
    assert design.k_bz == pytest.approx(0.8 * r.k_bz, rel=ROUND_OFF_RTOL)
    out = {}
    for name in ("ccsmc", "pid"):
        gains = fixed_gains(name, r)  # the gains stay; only the model inside the controller is off
        out[name] = [control.run(r, controller=name, gains=gains, trajectory=traj, errors=e).metrics()
                     for e in (ErrorSources(), off)]
    assert out["ccsmc"][0]["tracking_max_y1"] != out["ccsmc"][1]["tracking_max_y1"]
    assert out["pid"][0] == out["pid"][1]  # the P-PI loops have no friction or stiffness model


def test_studies_keep_the_gains_of_the_design_point(rig):
    at_side = rig.with_changes(X_g=0.1)
    assert control.default_gains("ccsmc", at_side)["lambda"] != control.default_gains("ccsmc", rig)["lambda"]
    fixed = fixed_gains("ccsmc", at_side)
    assert fixed == control.default_gains("ccsmc", rig.with_changes(**GAIN_DESIGN_POINT))
    assert fixed_gains("ccsmc", at_side, {"kappa": 1.0})["kappa"] == 1.0
    # a grid study runs every point with them: the same as running each point with those gains by hand
    grid = pitch_grid(rig, [0.1], [0.2], duration_s=0.3, controller="ccsmc", workers=1)
    traj = control.point_to_point(distance_m=0.2, v_max=0.1, a_max=1.0, duration_s=0.3)
    by_hand = control.run(rig.with_changes(X_g=0.1, Z_g=0.2), controller="ccsmc", gains=fixed, trajectory=traj)
    assert grid.pitch_max[0, 0] == by_hand.metrics()["pitch_max"]


def test_a_grid_study_runs_with_sensor_noise_seeded_per_point(rig):
    """Sensor noise in a grid study (a pitch_study's noise): each point draws from a generator
    spawned from the seed, so the same seed gives the same grid whatever order the points run in,
    and the noise changes the result."""
    noisy = {"sensors": SensorModel(noise_std=(0.0, 0.0, 5e-8, 5e-8, 0.0))}
    kw = dict(duration_s=0.2, controller="pid", plant_options=noisy, seed=3)
    serial = pitch_grid(rig, [0.0, 0.1], [0.0], workers=1, **kw)
    parallel = pitch_grid(rig, [0.0, 0.1], [0.0], workers=2, **kw)
    assert np.array_equal(serial.pitch_max, parallel.pitch_max) and np.array_equal(serial.sync_max, parallel.sync_max)
    quiet = pitch_grid(rig, [0.0, 0.1], [0.0], duration_s=0.2, controller="pid", workers=1)
    assert not np.array_equal(serial.sync_max, quiet.sync_max)


def test_error_sources_refuse_bad_values():
    with pytest.raises(ValueError, match="feedback"):
        ErrorSources(feedback="tachometer")
    with pytest.raises(ValueError, match="wavelength"):
        LeadError(periodic_um=1.0, wavelength_m=0.0)
    with pytest.raises(ValueError, match="design_friction"):
        ErrorSources(design_friction=(-1.5, 0.0))
