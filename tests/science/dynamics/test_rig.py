import json

import numpy as np
import pytest

from ddfs.science.dynamics import modes, system_matrices
from ddfs.science.dynamics.sweep import sweep
from ddfs.science.errors import InvalidInput
from ddfs.science.identification.updating import Target, TargetMode, update_model
from ddfs.science.rig import (RigParameters, RigValidationError, parameter_schema, reflected_rotor_mass, x_g_beyond_half_l,
                              x_g_error)
from tests.science.dynamics.rigs import BASE, rig
from tests.tolerances import ROUND_OFF_RTOL, DYN_FREQ_RTOL, DYN_MATRIX_RTOL, PRINTED_1DP_ABS, READING_EQUAL_RTOL


def _errors(data):
    with pytest.raises(RigValidationError) as info:
        RigParameters.from_dict(data)
    return {e["field"]: e["message"] for e in info.value.errors}


def test_all_problems_are_reported_at_once():
    data = dict(BASE, m_s=-1.0, k_bx="stiff", X_g=0.5, colour="red")
    del data["L"]
    errs = _errors(data)
    assert "m_s" in errs and "> 0 kg" in errs["m_s"] and "-1.0" in errs["m_s"]
    assert "k_bx" in errs and "'stiff'" in errs["k_bx"]
    assert "L" in errs and "required" in errs["L"]
    assert "colour" in errs and "unknown" in errs["colour"]


def test_x_g_beyond_half_screw_distance_is_rejected():
    errs = _errors(dict(BASE, X_g=0.41))
    assert "X_g" in errs and "L/2" in errs["X_g"]


def test_the_bound_on_x_g_is_one_test_everywhere_it_is_checked():
    """|X_g| = L/2 is allowed and a hair beyond is refused, in the same words, by the rig, a
    modes() override, an updating target and (counted) a sweep's grid: one test (x_g_beyond_half_l)."""
    half = BASE["L"] / 2.0
    beyond = float(np.nextafter(half, np.inf))
    said = f"|X_g| must be <= L/2 = {half!r} m, got {-beyond!r}"
    assert x_g_error(-half, BASE["L"]) is None and x_g_error(-beyond, BASE["L"]) == said
    assert list(x_g_beyond_half_l(np.array([-beyond, -half, 0.0, half, beyond]), BASE["L"])) == [True, False, False, False, True]
    assert _errors(dict(BASE, X_g=-beyond))["X_g"] == said
    p = rig()
    assert modes(p, X_g=-half).modes and RigParameters.from_dict(dict(BASE, X_g=half)).X_g == half
    with pytest.raises(InvalidInput) as info:
        modes(p, X_g=-beyond)
    assert str(info.value) == said
    with pytest.raises(InvalidInput) as info:
        update_model(p, [Target(modes=(TargetMode(30.0),), X_g=-beyond, label="far")])
    assert str(info.value) == f"target 'far': {said}"
    with pytest.raises(RigValidationError) as info:
        sweep(p, {"X_g": [0.0, half, beyond, -beyond]})
    assert info.value.errors == [{"field": "X_g", "message": "|X_g| must be <= L/2 at every grid point; 2 points violate it"}]


@pytest.mark.parametrize("bad", [True, float("nan"), float("inf"), None])
def test_non_numeric_and_non_finite_are_rejected(bad):
    assert "k_e1" in _errors(dict(BASE, k_e1=bad))


def test_nested_groups_are_validated():
    errs = _errors(dict(BASE, friction={"y1": {"F_C": 1, "F_S": 2, "v_s": 0, "F_v": 0}},
                        damping={"model": "modal", "ratios": [0.02, 1.5]}))
    assert "friction.y1.v_s" in errs and "friction.y2" in errs and "damping.ratios[1]" in errs


def test_round_trip_through_json():
    p = rig(X_g=0.1, Z_g=0.2, lead=0.005, J_gz=None,
            friction={a: {"F_C": 30.0, "F_S": 110.0, "v_s": 1.2e-3, "F_v": 0.005} for a in ("y1", "y2")},
            motors={a: {"J": 1.67e-4, "B": 2.3e-4, "k_t": 1.37, "k_a": 8.4} for a in ("y1", "y2")},
            damping={"model": "rayleigh", "alpha": 1.0, "beta": 1e-5})
    again = RigParameters.from_dict(json.loads(json.dumps(p.to_dict())))
    assert again == p
    assert again.friction["y1"].delta == 2.0


def test_inertias_fall_back_to_eq22():
    p = rig(J_gz=None, J_gx=None, m_y1=7.53, m_y2=7.61, m_s=510.0)
    total = 7.53 + 7.61 + 510.0
    assert p.J_gz_effective == pytest.approx(total * 0.8**2 / 12, rel=DYN_MATRIX_RTOL)
    assert p.J_gx_effective == pytest.approx(total * 0.45**2 / 12, rel=DYN_MATRIX_RTOL)
    assert p.J_gz_effective == pytest.approx(28.0, abs=PRINTED_1DP_ABS)  # the paper's Table 1 prints 78
    assert rig().J_gz_effective == 78.0


def test_with_changes_validates():
    assert rig().with_changes(Z_g=0.3).Z_g == 0.3
    with pytest.raises(RigValidationError):
        rig().with_changes(k_bz=0.0)


def test_schema_lists_every_field_with_units():
    schema = {s["name"]: s for s in parameter_schema()}
    for name in ("m_y1", "k_e1", "X_g", "friction.<axis>.F_C", "motors.<axis>.k_t", "damping.ratios"):
        assert name in schema
    assert schema["k_bz"]["unit"] == "N/m" and schema["k_bz"]["required"]
    assert schema["Z_g"]["default"] == 0.0 and not schema["J_gz"]["required"]


def test_stored_rigs_without_a_drive_inertia_field_keep_the_old_reading():
    old = rig()
    assert old.drive_inertia == "nut_only" and old.m_r1_effective == old.m_r2_effective == 0.0
    assert RigParameters.from_dict(old.to_dict()) == old


def test_rotor_inertia_and_lead_describe_the_same_rig_as_the_reflected_mass():
    motors = {ax: {"J": J, "B": 2e-4, "k_t": 1.37, "k_a": 8.0} for ax, J in (("y1", 1.67e-4), ("y2", 1.65e-4))}
    by_rotor = rig(drive_inertia="rotor_and_lead", lead=5e-3, motors=motors)
    m_r = {ax: reflected_rotor_mass(m["J"], 5e-3) for ax, m in motors.items()}
    by_mass = rig(drive_inertia="reflected_mass", m_r1=m_r["y1"], m_r2=m_r["y2"], lead=5e-3, motors=motors)
    assert by_rotor.m_r1_effective == pytest.approx(263.7, abs=PRINTED_1DP_ABS)
    for model in ("paper", "two_dof"):
        for a, b in zip(system_matrices(by_rotor, model=model), system_matrices(by_mass, model=model)):
            np.testing.assert_allclose(a, b, rtol=READING_EQUAL_RTOL, atol=0.0)
    np.testing.assert_allclose(modes(by_rotor, Z_g=0.1).frequencies_hz, modes(by_mass, Z_g=0.1).frequencies_hz,
                               rtol=DYN_FREQ_RTOL)
    M, _ = system_matrices(by_mass)
    assert M[0, 0] == pytest.approx(7.53 + m_r["y1"], rel=ROUND_OFF_RTOL) and M[1, 1] == pytest.approx(7.61 + m_r["y2"], rel=ROUND_OFF_RTOL)
    for p in (by_rotor, by_mass):
        assert RigParameters.from_dict(json.loads(json.dumps(p.to_dict()))) == p


def test_drive_inertia_reading_is_checked_against_its_fields():
    with pytest.raises(RigValidationError) as e:
        rig(drive_inertia="reflected_mass", m_r1=200.0)
    assert [x["field"] for x in e.value.errors] == ["m_r2"]
    with pytest.raises(RigValidationError) as e:
        rig(drive_inertia="rotor_and_lead")
    assert {x["field"] for x in e.value.errors} == {"lead", "motors"}
    with pytest.raises(RigValidationError) as e:
        rig(m_r1=200.0)
    assert "only used with drive_inertia = 'reflected_mass'" in e.value.errors[0]["message"]
    with pytest.raises(RigValidationError) as e:
        rig(drive_inertia="flywheel")
    assert e.value.errors[0]["field"] == "drive_inertia"
    with pytest.raises(RigValidationError):
        rig(drive_inertia="reflected_mass", m_r1=-1.0, m_r2=1.0)
