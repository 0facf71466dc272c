import numpy as np
import pytest

from ddfs.science.dynamics import corner_displacements, location_vector, point_matrix
from ddfs.science.dynamics.kinematics import is_location
from ddfs.science.dynamics.model import check_model
from tests.science.dynamics.rigs import rig
from tests.tolerances import ROUND_OFF_RTOL


def test_nut_attachment_points_follow_eq5():
    p = rig(X_g=0.1, Z_g=0.2)
    q = np.array([0.0, 0.0, 1e-5, 2e-5, -3e-5])  # y, theta_gz, theta_gx
    # attachment of screw 1 at x = -L/2 about the geometric centre, in the screw plane z = 0
    u1 = point_matrix(p, (-p.L / 2, 0.0, 0.0)) @ q
    u2 = point_matrix(p, (p.L / 2, 0.0, 0.0)) @ q
    assert u1[1] == pytest.approx(q[2] - p.l1 * q[3] + p.Z_g * q[4], rel=ROUND_OFF_RTOL)
    assert u2[1] == pytest.approx(q[2] + p.l2 * q[3] + p.Z_g * q[4], rel=ROUND_OFF_RTOL)


def test_corner_displacements_from_yaw_and_pitch_eq8_9():
    p = rig()
    yaw = corner_displacements(p, np.array([0, 0, 0, 1e-4, 0.0]))
    # eq. 8: blocks at y = -a/2 move +a/2 theta along x
    assert yaw["c1"][0] == pytest.approx(p.a / 2 * 1e-4, rel=ROUND_OFF_RTOL)
    assert yaw["c3"][0] == pytest.approx(-p.a / 2 * 1e-4, rel=ROUND_OFF_RTOL)
    assert yaw["c2"][1] == pytest.approx(p.L / 2 * 1e-4, rel=ROUND_OFF_RTOL)
    pitch = corner_displacements(p, np.array([0, 0, 0, 0, 1e-4]))
    assert pitch["c1"][2] == pytest.approx(-p.a / 2 * 1e-4, rel=ROUND_OFF_RTOL) and pitch["c4"][2] == pytest.approx(p.a / 2 * 1e-4, rel=ROUND_OFF_RTOL)
    shapes = corner_displacements(p, np.eye(5))
    assert shapes["c2"].shape == (3, 5)


def test_location_vectors():
    p = rig()
    np.testing.assert_array_equal(location_vector(p, "y2"), [0, 1, 0, 0, 0])
    np.testing.assert_array_equal(location_vector(p, "c1"), location_vector(p, "c1.y"))
    with pytest.raises(ValueError, match="unknown location"):
        location_vector(p, "c9.q")


@pytest.mark.parametrize("model", ["paper", "two_dof"])
def test_is_location_says_what_location_vector_maps(model):
    """is_location is True exactly where location_vector returns a row (else it raises)."""
    params = rig()
    names = ["y", "y1", "y2", "theta_gz", "theta_gx", "z", "c1", "c3.z", "c2.x", "c4.q", "c5.y", "", "."]
    names += list(check_model("paper"))
    for name in names:
        known = is_location(params, name, model=model)
        try:
            location_vector(params, name, model=model)
            mapped = True
        except ValueError:
            mapped = False
        assert known == mapped, name
