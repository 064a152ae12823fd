"""Robot pose conventions: round trips, known values, bad input."""

import numpy as np
import pytest

from binpick.errors import UnknownNameError
from binpick.geometry.robot_pose import (ROTATION_CONVENTIONS, R_from_euler_zyx_deg, T_from_robot_pose,
                                         robot_pose_from_T, rotvec_from_R)
from binpick.geometry.transforms import make_T, rotation_about_axis


def _random_T(rng):
    axis = rng.normal(size=3)
    return make_T(rotation_about_axis(axis, rng.uniform(0, np.pi)), rng.uniform(-1, 1, 3))


@pytest.mark.parametrize("convention", list(ROTATION_CONVENTIONS))
def test_round_trip(convention):
    rng = np.random.default_rng(3)
    for _ in range(50):
        T = _random_T(rng)
        v = robot_pose_from_T(T, convention)
        assert v.shape == (3 + ROTATION_CONVENTIONS[convention],)
        np.testing.assert_allclose(v[:3], 1e3 * T[:3, 3])  # millimetres
        np.testing.assert_allclose(T_from_robot_pose(v, convention), T, atol=1e-9)


def test_known_values():
    # UR: tool pointing down = a half turn about x: rotvec (pi, 0, 0)
    T = make_T(np.diag([1.0, -1.0, -1.0]), np.array([0.4, 0.1, 0.2]))
    v = robot_pose_from_T(T, "axis_angle")
    np.testing.assert_allclose(v[:3], [400, 100, 200])
    assert abs(abs(v[3]) - np.pi) < 1e-9 and abs(v[4]) < 1e-9 and abs(v[5]) < 1e-9
    np.testing.assert_allclose(robot_pose_from_T(T, "quaternion")[3:], [0, 1, 0, 0], atol=1e-12)
    # KUKA A, B, C = 90, 0, 0: a quarter turn about z
    np.testing.assert_allclose(R_from_euler_zyx_deg([90, 0, 0]), rotation_about_axis(np.array([0, 0, 1.0]), np.pi / 2),
                               atol=1e-12)
    np.testing.assert_allclose(rotvec_from_R(np.eye(3)), 0)


def test_bad_input():
    with pytest.raises(UnknownNameError, match="axis_angle"):
        robot_pose_from_T(np.eye(4), "rpy")
    with pytest.raises(ValueError, match="6 finite numbers"):
        T_from_robot_pose([1, 2, 3], "axis_angle")
    with pytest.raises(ValueError, match="finite"):
        T_from_robot_pose([1, 2, 3, np.nan, 0, 0], "axis_angle")
    with pytest.raises(ValueError, match="length 0"):
        T_from_robot_pose([0, 0, 0, 0, 0, 0, 0], "quaternion")
