import numpy as np

from binpick.geometry.trajectory import cartesian_path, trapezoid_progress
from binpick.geometry.transforms import make_T, rotation_about_axis, rotation_angle_between


def test_progress_is_monotone_from_0_to_1():
    u = trapezoid_progress(np.linspace(0, 2, 101), 2.0)
    assert u[0] == 0 and u[-1] == 1 and np.all(np.diff(u) >= 0)


def test_path_respects_speed_and_acceleration_limits():
    T0 = make_T(np.eye(3), np.zeros(3))
    T1 = make_T(rotation_about_axis(np.array([0, 0, 1.0]), 1.0), np.array([0.6, 0.2, -0.1]))
    dt = 0.002
    t, poses = cartesian_path(T0, T1, 0.5, 2.0, 1.5, 5.0, dt)
    p = poses[:, :3, 3]
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    a = np.abs(np.diff(v)) / dt
    assert v.max() <= 0.5 * 1.01 and a.max() <= 2.0 * 1.05
    w = np.array([rotation_angle_between(poses[i, :3, :3], poses[i + 1, :3, :3]) for i in range(len(t) - 1)]) / dt
    assert w.max() <= 1.5 * 1.01
    np.testing.assert_allclose(poses[-1], T1, atol=1e-9)
    np.testing.assert_allclose(poses[0], T0, atol=1e-9)
