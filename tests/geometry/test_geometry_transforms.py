from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from binpick.geometry.transforms import (
    R_align_z,
    R_from_quat_wxyz,
    R_to_euler_zyz,
    compose,
    euler_zyz_to_R,
    invert_T,
    make_T,
    quat_wxyz_from_R,
    rotation_about_axis,
    rotation_angle_between,
    transform_points,
)

RNG = np.random.default_rng(0)


def random_R(n: int = 20) -> list[np.ndarray]:
    return list(Rotation.random(n, random_state=1).as_matrix())


def test_make_invert_compose_transform_points() -> None:
    for R in random_R(5):
        t = RNG.normal(size=3)
        T = make_T(R, t)
        assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
        np.testing.assert_allclose(compose(T, invert_T(T)), np.eye(4), atol=1e-12)
        P = RNG.normal(size=(7, 3))
        np.testing.assert_allclose(transform_points(T, P), P @ R.T + t, atol=1e-12)
        np.testing.assert_allclose(transform_points(invert_T(T), transform_points(T, P)), P, atol=1e-12)
    A, B, C = (make_T(R, RNG.normal(size=3)) for R in random_R(3))
    np.testing.assert_allclose(compose(A, B, C), A @ B @ C, atol=1e-12)
    np.testing.assert_allclose(compose(A), A)
    assert transform_points(A, np.zeros((0, 3))).shape == (0, 3)


def test_rotation_about_axis_known_and_scipy() -> None:
    Rz90 = rotation_about_axis(np.array([0.0, 0.0, 2.0]), np.pi / 2)
    np.testing.assert_allclose(Rz90 @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    axis = np.array([1.0, -2.0, 0.5])
    want = Rotation.from_rotvec(axis / np.linalg.norm(axis) * 0.7).as_matrix()
    np.testing.assert_allclose(rotation_about_axis(axis, 0.7), want, atol=1e-12)


def test_quaternion_round_trip_and_scipy_order() -> None:
    half_turns = [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    for R in random_R(50) + [np.eye(3), *half_turns]:
        q = quat_wxyz_from_R(R)
        assert q[0] >= 0 and np.isclose(np.linalg.norm(q), 1.0)
        np.testing.assert_allclose(R_from_quat_wxyz(q), R, atol=1e-12)
        xyzw = Rotation.from_matrix(R).as_quat()
        wxyz = np.r_[xyzw[3], xyzw[:3]]
        assert min(np.abs(q - wxyz).max(), np.abs(q + wxyz).max()) < 1e-12
    # MuJoCo order: 90° about z is (cos 45°, 0, 0, sin 45°)
    np.testing.assert_allclose(
        quat_wxyz_from_R(rotation_about_axis(np.array([0, 0, 1.0]), np.pi / 2)),
        [np.sqrt(0.5), 0, 0, np.sqrt(0.5)],
        atol=1e-15,
    )
    np.testing.assert_allclose(R_from_quat_wxyz(np.array([2.0, 0, 0, 0])), np.eye(3))


def test_rotation_angle_between() -> None:
    R = random_R(1)[0]
    axis = np.array([0.3, 0.4, -0.1])
    for angle in (0.0, 1e-9, 0.3, 2.0, np.pi):
        d = rotation_about_axis(axis, angle)
        assert rotation_angle_between(R, R @ d) == pytest.approx(angle, abs=1e-12)
    assert rotation_angle_between(np.eye(3), np.eye(3)) == 0.0


@pytest.mark.parametrize(
    "z", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0.2, -0.3, -0.9], [0.995, 0.1, 0.0]]
)
def test_R_align_z(z: list[float]) -> None:
    zz = np.asarray(z, float) / np.linalg.norm(z)
    for yaw in (0.0, 0.8, -2.5):
        R = R_align_z(np.asarray(z, float) * 3.0, yaw)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], zz, atol=1e-12)
        R0 = R_align_z(zz)
        np.testing.assert_allclose(R, R0 @ rotation_about_axis(np.array([0, 0, 1.0]), yaw), atol=1e-12)


def test_R_align_z_documented_choices() -> None:
    np.testing.assert_allclose(R_align_z(np.array([0, 0, -1.0])), np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    np.testing.assert_allclose(R_align_z(np.array([0, 0, 1.0])), np.eye(3), atol=1e-15)
    # x axis is world x projected onto the plane orthogonal to z
    z = np.array([0.3, 0.2, -0.9])
    x = R_align_z(z)[:, 0]
    assert x[0] > 0 and abs(x @ z) < 1e-12 and abs(x[1] * z[2] - x[2] * z[1]) < 1e-12


def explicit_zyz(a: float, b: float, g: float) -> np.ndarray:
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    return np.array(
        [
            [ca * cb * cg - sa * sg, -ca * cb * sg - sa * cg, ca * sb],
            [sa * cb * cg + ca * sg, -sa * cb * sg + ca * cg, sa * sb],
            [-sb * cg, sb * sg, cb],
        ]
    )


def test_euler_zyz_matches_scipy_and_paper_matrix() -> None:
    angles = np.column_stack(
        [RNG.uniform(-np.pi, np.pi, 40), RNG.uniform(0, np.pi, 40), RNG.uniform(-np.pi, np.pi, 40)]
    )
    for a, b, g in angles:
        R = euler_zyz_to_R(a, b, g)
        np.testing.assert_allclose(R, Rotation.from_euler("ZYZ", [a, b, g]).as_matrix(), atol=1e-12)
        np.testing.assert_allclose(R, explicit_zyz(a, b, g), atol=1e-12)
        a2, b2, g2 = R_to_euler_zyz(R)
        np.testing.assert_allclose([a2, b2, g2], [a, b, g], atol=1e-9)


@pytest.mark.parametrize("beta", [0.0, np.pi, 1e-12, np.pi - 1e-12])
def test_euler_zyz_gimbal_lock(beta: float) -> None:
    R = euler_zyz_to_R(0.4, beta, -1.1)
    a, b, g = R_to_euler_zyz(R)
    assert g == 0.0 or abs(np.sin(b)) > 1e-9
    np.testing.assert_allclose(euler_zyz_to_R(a, b, g), R, atol=1e-9)


def test_euler_zyz_round_trip_random_R() -> None:
    for R in random_R(30):
        np.testing.assert_allclose(euler_zyz_to_R(*R_to_euler_zyz(R)), R, atol=1e-12)


def test_shape_errors() -> None:
    with pytest.raises(ValueError, match=r"R must have shape \(3, 3\)"):
        make_T(np.eye(4), np.zeros(3))
    with pytest.raises(ValueError, match=r"t must have shape \(3,\)"):
        make_T(np.eye(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"P must have shape \(N, 3\)"):
        transform_points(np.eye(4), np.zeros(3))
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        invert_T(np.eye(3))
    with pytest.raises(ValueError, match="last row"):
        invert_T(np.ones((4, 4)))
    with pytest.raises(ValueError, match="at least one"):
        compose()
    with pytest.raises(ValueError, match=r"q must have shape \(4,\)"):
        R_from_quat_wxyz(np.zeros(3))
    with pytest.raises(ValueError, match="non-zero"):
        R_from_quat_wxyz(np.zeros(4))
    with pytest.raises(ValueError, match="non-zero"):
        rotation_about_axis(np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="non-zero"):
        R_align_z(np.zeros(3))
    with pytest.raises(ValueError, match=r"z_axis must have shape \(3,\)"):
        R_align_z(np.zeros(2))
