"""Eq. 20 friction model: closed-form values, oddness, analytic Jacobian."""

import numpy as np
import pytest

from ddfs.science.friction_model import (
    PARAMETER_NAMES,
    StribeckParameters,
    friction_force,
    friction_force_jacobian,
)
from tests.tolerances import FEW_ULP_RTOL, FRICTION_AT_REST_RTOL, FRICTION_MODEL_JACOBIAN_RTOL

PARAMS = StribeckParameters(F_C=30.2017, F_S=117.7352, v_s=73.2533e-3 / 60.0, delta=1.7, F_v=120.0)


def test_closed_form_values():
    v_s = PARAMS.v_s
    # At v = v_s the Stribeck term is exp(-1) whatever delta is.
    expected = PARAMS.F_C + (PARAMS.F_S - PARAMS.F_C) * np.exp(-1.0) + PARAMS.F_v * v_s
    assert friction_force(v_s, PARAMS) == pytest.approx(expected, rel=FEW_ULP_RTOL)
    # Far above v_s: Coulomb plus viscous.
    assert friction_force(1.0, PARAMS) == pytest.approx(PARAMS.F_C + PARAMS.F_v, rel=FEW_ULP_RTOL)
    # Approaching rest: static friction; at rest eq. 20 is undefined and the map returns 0.
    assert friction_force(1e-12, PARAMS) == pytest.approx(PARAMS.F_S, rel=FRICTION_AT_REST_RTOL)
    assert friction_force(0.0, PARAMS) == 0.0


def test_force_is_odd_in_velocity_viscous_term_included():
    v = np.geomspace(1e-5, 0.3, 50)
    np.testing.assert_array_equal(friction_force(-v, PARAMS), -friction_force(v, PARAMS))


def test_jacobian_matches_central_differences():
    v = np.concatenate((np.geomspace(1e-5, 0.3, 40), -np.geomspace(2e-5, 0.2, 17)))
    analytic = friction_force_jacobian(v, PARAMS)
    assert analytic.shape == (v.size, 5)
    base = PARAMS.as_array()
    for k, name in enumerate(PARAMETER_NAMES):
        h = 1e-6 * abs(base[k])
        up, down = base.copy(), base.copy()
        up[k] += h
        down[k] -= h
        numeric = (
            friction_force(v, StribeckParameters.from_array(up))
            - friction_force(v, StribeckParameters.from_array(down))
        ) / (2 * h)
        scale = np.max(np.abs(numeric))
        np.testing.assert_allclose(
            analytic[:, k], numeric, rtol=0, atol=FRICTION_MODEL_JACOBIAN_RTOL * scale, err_msg=name
        )


def test_round_trip_dict_and_defaults():
    assert StribeckParameters.from_dict(PARAMS.to_dict()) == PARAMS
    # Table 1 gives no delta: the rig's friction field may omit it, 2 is assumed.
    assert StribeckParameters.from_dict({"F_C": 1, "F_S": 2, "v_s": 0.01, "F_v": 0}).delta == 2.0


@pytest.mark.parametrize(
    "bad", [dict(v_s=0.0), dict(delta=-1.0), dict(F_C=-1.0), dict(F_S=float("nan"))]
)
def test_invalid_parameters_are_refused(bad):
    values = {**PARAMS.to_dict(), **bad}
    with pytest.raises(ValueError):
        StribeckParameters(**values)


def test_nan_velocity_is_refused():
    with pytest.raises(ValueError, match="NaN"):
        friction_force(np.array([0.1, np.nan]), PARAMS)
