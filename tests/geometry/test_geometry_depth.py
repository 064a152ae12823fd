"""XYZ images from planar depth, robust pick points, and the paper's eq (2) and (4)."""

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from binpick.errors import ConfigError, ImageError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.depth import point_at, xyz_image
from binpick.geometry.transforms import (
    compose,
    euler_zyz_to_R,
    make_T,
    transform_points,
)

INTR = CameraIntrinsics(64, 48, fx=50.0, fy=52.0, cx=31.7, cy=23.4, dist=(-0.2, 0.05, 0.001, -0.0005, 0.0))
N = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])  # plane n . X = D, camera frame
D = 0.8


def _plane_depth() -> np.ndarray:
    """Planar depth of the plane, rays from OpenCV's own (independent) undistortion."""
    v, u = np.mgrid[0:INTR.height, 0:INTR.width]
    uv = np.column_stack([u.ravel(), v.ravel()]).astype(np.float64)[:, None, :]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    xy = cv2.undistortPoints(uv, INTR.K, np.array(INTR.dist), criteria=crit).reshape(-1, 2)
    rays = np.column_stack([xy, np.ones(len(xy))])
    return (D / (rays @ N)).reshape(INTR.height, INTR.width)


def test_plane_round_trip() -> None:
    xyz = xyz_image(_plane_depth(), INTR)
    assert xyz.shape == (48, 64, 3) and xyz.dtype == np.float32
    P = xyz.reshape(-1, 3).astype(np.float64)
    np.testing.assert_allclose(P @ N, D, atol=1e-6)  # on the plane (metres)
    v, u = np.mgrid[0:48, 0:64]
    np.testing.assert_allclose(project_points(P, INTR), np.column_stack([u.ravel(), v.ravel()]), atol=1e-3)


def test_invalid_depth_is_nan() -> None:
    depth = _plane_depth()
    depth[0, 0], depth[1, 1], depth[2, 2], depth[3, 3] = 0.0, np.nan, np.inf, -1.0
    xyz = xyz_image(depth, INTR)
    assert np.all(np.isnan(xyz[[0, 1, 2, 3], [0, 1, 2, 3]]))
    assert np.isfinite(xyz).sum() == (48 * 64 - 4) * 3
    with pytest.raises(ImageError, match="intrinsics"):
        xyz_image(depth[:, :-1], INTR)


def test_point_at_with_holes() -> None:
    depth = _plane_depth()
    truth = xyz_image(depth, INTR)[20, 30].astype(np.float64)
    np.testing.assert_allclose(point_at(xyz_image(depth, INTR), (30.2, 19.8)), truth, atol=5e-4)
    depth[17:24, 27:34] = 0.0  # a 7 x 7 hole: the r = 3 window is empty and grows
    depth[16, 30] = 0.3  # an outlier at the hole's rim
    np.testing.assert_allclose(point_at(xyz_image(depth, INTR), (30, 20), radius_px=3), truth, atol=1e-3)
    depth[5:40, 10:50] = 0.0  # larger than the 4 r window
    assert point_at(xyz_image(depth, INTR), (30, 20), radius_px=3) is None
    assert point_at(xyz_image(depth, INTR), (0, 0)) is not None  # clipped at the image corner
    with pytest.raises(ImageError):
        point_at(xyz_image(depth, INTR), (64, 0))
    with pytest.raises(ConfigError):
        point_at(xyz_image(depth, INTR), (0, 0), radius_px=0)


def test_paper_eq2_euler_zyz() -> None:
    rng = np.random.default_rng(2)
    for a, b, g in rng.uniform(-np.pi, np.pi, size=(20, 3)):
        ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
        paper = np.array([
            [ca * cb * cg - sa * sg, -ca * cb * sg - sa * cg, ca * sb],
            [sa * cb * cg + ca * sg, -sa * cb * sg + ca * cg, sa * sb],
            [-sb * cg, sb * sg, cb],
        ])
        np.testing.assert_allclose(euler_zyz_to_R(a, b, g), paper, atol=1e-12)
        np.testing.assert_allclose(paper, Rotation.from_euler("ZYZ", [a, b, g]).as_matrix(), atol=1e-12)


def test_paper_eq4_robot_from_camera_from_part() -> None:
    R_rc, t_rc = euler_zyz_to_R(0.3, np.pi - 0.1, -0.4), np.array([0.5, -0.1, 0.9])  # camera in robot
    R_cp, t_cp = euler_zyz_to_R(1.2, 0.2, 0.0), np.array([0.02, -0.03, 0.7])  # part in camera
    T_rp = compose(make_T(R_rc, t_rc), make_T(R_cp, t_cp))
    p_part = np.array([[0.01, 0.02, 0.005], [0.0, 0.0, 0.0]])
    expected = (R_rc @ (R_cp @ p_part.T + t_cp[:, None]) + t_rc[:, None]).T
    np.testing.assert_allclose(transform_points(T_rp, p_part), expected, atol=1e-12)
    np.testing.assert_allclose(T_rp[:3, 3], R_rc @ t_cp + t_rc, atol=1e-12)


def test_surface_normal_of_a_tilted_plane_points_to_the_camera():
    from binpick.geometry.depth import surface_normal

    rng = np.random.default_rng(0)
    n_true = np.array([0.2, -0.1, -1.0])
    n_true /= np.linalg.norm(n_true)
    uv = rng.uniform(-0.05, 0.05, (200, 2))
    e1 = np.cross(n_true, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n_true, e1)
    pts = np.array([0.0, 0.0, 0.8]) + uv[:, :1] * e1 + uv[:, 1:] * e2
    pts[::17] = np.nan  # holes are ignored
    n = surface_normal(pts, towards=np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(n, n_true, atol=1e-9)
    np.testing.assert_allclose(surface_normal(pts, towards=np.array([0.0, 0.0, 1.0])), -n_true, atol=1e-9)
    assert surface_normal(pts[:4]) is None
    assert surface_normal(np.outer(np.linspace(0, 1, 20), [1.0, 2.0, 3.0])) is None  # a line


def test_normal_image_of_a_tilted_plane():
    from binpick.geometry.depth import normal_image

    intr = CameraIntrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)
    n_true = np.array([0.3, 0.0, -1.0]) / np.linalg.norm([0.3, 0.0, -1.0])
    # plane n·X = -0.8 seen through the pixel rays: z = -0.8 / (n·r) with r = (x_n, y_n, 1)
    u, v = np.meshgrid(np.arange(64), np.arange(48))
    r = np.stack([(u - 31.5) / 60.0, (v - 23.5) / 60.0, np.ones_like(u, float)], axis=2)
    depth = (-0.8 / (r @ n_true)).astype(np.float32)
    n = normal_image(xyz_image(depth, intr))
    inner = n[5:-5, 5:-5].reshape(-1, 3)
    np.testing.assert_allclose(inner, np.broadcast_to(n_true, inner.shape), atol=1e-4)
    assert np.isnan(n[0, 0]).all()
