from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from binpick.geometry.camera import (
    CameraIntrinsics,
    backproject,
    distort_normalized,
    intersect_ray_plane,
    pixel_to_plane,
    pixels_to_rays,
    project_points,
    undistort_normalized,
    undistort_pixels,
)
from binpick.geometry.transforms import R_align_z, make_T

DIST = (-0.28, 0.09, 0.0012, -0.0009, -0.015)
CAM = CameraIntrinsics(640, 480, 600.0, 602.0, 322.4, 236.9, DIST)
RNG = np.random.default_rng(3)


def image_pixels(intr: CameraIntrinsics, n: int = 500) -> np.ndarray:
    uv = RNG.uniform([0, 0], [intr.width - 1, intr.height - 1], size=(n, 2))
    corners = np.array([[0, 0], [intr.width - 1, 0], [0, intr.height - 1], [intr.width - 1, intr.height - 1]])
    return np.vstack([uv, corners])


def test_intrinsics_K_and_from_fovy() -> None:
    np.testing.assert_array_equal(CAM.K, [[600.0, 0, 322.4], [0, 602.0, 236.9], [0, 0, 1]])
    c = CameraIntrinsics.from_fovy(640, 480, math.radians(60))
    assert c.fx == c.fy == pytest.approx(240 / math.tan(math.radians(30)))
    assert (c.cx, c.cy) == (319.5, 239.5)
    # the top edge of the canvas (v = -0.5) is at half the vertical fov
    ray = pixels_to_rays(np.array([[c.cx, -0.5]]), c)[0]
    assert math.atan2(-ray[1], ray[2]) == pytest.approx(math.radians(30))


def test_intrinsics_dict_round_trip_and_without_distortion() -> None:
    d = CAM.to_dict()
    assert set(d) == {"K", "dist", "width", "height"}
    assert d["dist"] == list(DIST) and isinstance(d["K"][0], list)
    assert CameraIntrinsics.from_dict(d) == CAM
    assert CameraIntrinsics.from_dict({**d, "dist": list(DIST[:4])}).dist == (*DIST[:4], 0.0)
    assert CameraIntrinsics.from_dict({k: v for k, v in d.items() if k != "dist"}).dist == (0.0,) * 5
    u = CAM.without_distortion()
    assert u.dist == (0.0,) * 5 and u.K.tolist() == CAM.K.tolist()
    with pytest.raises(ValueError, match="lacks"):
        CameraIntrinsics.from_dict({"K": d["K"]})
    with pytest.raises(ValueError, match="skew"):
        CameraIntrinsics.from_dict({**d, "K": [[600, 1, 320], [0, 600, 240], [0, 0, 1]]})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"width": 0}, "width"),
        ({"height": -3}, "height"),
        ({"width": 10.5}, "width"),
        ({"fx": 0.0}, "fx and fy"),
        ({"fy": -1.0}, "fx and fy"),
        ({"cx": math.nan}, "cx"),
        ({"dist": (0.1, 0.0)}, "5 finite"),
    ],
)
def test_intrinsics_validation(kwargs: dict, match: str) -> None:
    base = {"width": 64, "height": 48, "fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5}
    with pytest.raises(ValueError, match=match):
        CameraIntrinsics(**{**base, **kwargs})


def test_project_known_values() -> None:
    c = CAM.without_distortion()
    P = np.array([[0.0, 0.0, 2.0], [0.1, -0.2, 1.0], [1.0, 1.0, -1.0]])
    uv = project_points(P, c)
    np.testing.assert_allclose(uv[:2], [[322.4, 236.9], [322.4 + 60.0, 236.9 - 120.4]])
    assert np.all(np.isnan(uv[2]))
    # distortion: closed form for a point on the x axis with only k1
    k = CameraIntrinsics(640, 480, 500.0, 500.0, 320.0, 240.0, (-0.2, 0, 0, 0, 0))
    u = project_points(np.array([[0.5, 0.0, 1.0]]), k)[0, 0]
    assert u == pytest.approx(320 + 500 * 0.5 * (1 - 0.2 * 0.25))


def test_project_matches_cv2() -> None:
    P = backproject(image_pixels(CAM), RNG.uniform(0.3, 3.0, 504), CAM)
    want, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), CAM.K, np.array(DIST))
    got = project_points(P, CAM)
    assert np.abs(got - want.reshape(-1, 2)).max() < 1e-6


def test_undistort_matches_cv2() -> None:
    uv = image_pixels(CAM)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 500, 1e-12)
    want = cv2.undistortPoints(uv.reshape(-1, 1, 2), CAM.K, np.array(DIST), None, CAM.K, criteria=crit)
    assert np.abs(undistort_pixels(uv, CAM) - want.reshape(-1, 2)).max() < 1e-6


@pytest.mark.parametrize(
    "dist",
    [DIST, (0.4, 0.0, 0.0, 0.0, 0.0), (-0.4, 0.15, 0.002, 0.002, 0.0), (0.25, 0.1, -0.003, 0.002, 0.02)],
)
def test_distort_undistort_round_trip(dist: tuple) -> None:
    xy_d = RNG.uniform(-0.55, 0.55, size=(1000, 2))  # ~ a 90° diagonal field of view
    xy = undistort_normalized(xy_d, dist)
    assert np.abs(distort_normalized(xy, dist) - xy_d).max() < 1e-9
    xy = RNG.uniform(-0.6, 0.6, size=(1000, 2))
    assert np.abs(undistort_normalized(distort_normalized(xy, dist), dist) - xy).max() < 1e-6


def test_project_backproject_round_trip() -> None:
    uv = image_pixels(CAM)
    depth = RNG.uniform(0.2, 4.0, len(uv))
    P = backproject(uv, depth, CAM)
    np.testing.assert_allclose(P[:, 2], depth)
    assert np.abs(project_points(P, CAM) - uv).max() < 1e-6
    P2 = backproject(uv, depth, CAM, undistort=False)
    assert np.abs(project_points(P2, CAM, distort=False) - uv).max() < 1e-9
    rays = pixels_to_rays(uv, CAM)
    np.testing.assert_array_equal(rays[:, 2], 1.0)


def test_undistort_pixels_zero_distortion_is_identity() -> None:
    uv = image_pixels(CAM)
    np.testing.assert_allclose(undistort_pixels(uv, CAM.without_distortion()), uv, atol=1e-9)


def test_intersect_ray_plane() -> None:
    o, n = np.zeros(3), np.array([0.0, 0.0, 2.0])
    d, p0 = np.array([1.0, 0, 1]), np.array([0, 0, 3.0])
    np.testing.assert_allclose(intersect_ray_plane(o, d, p0, n), [3, 0, 3])
    np.testing.assert_allclose(intersect_ray_plane(o, d, p0, -n), [3, 0, 3])  # normal sign is irrelevant
    assert intersect_ray_plane(o, np.array([1.0, 0, 0]), np.array([0, 0, 3.0]), n) is None  # parallel
    assert intersect_ray_plane(o, np.array([0.0, 0, -1]), np.array([0, 0, 3.0]), n) is None  # behind
    with pytest.raises(ValueError, match="non-zero"):
        intersect_ray_plane(o, np.zeros(3), o, n)


def test_pixel_to_plane_top_down() -> None:
    # camera 1.2 m above the table looking straight down
    T_world_camera = make_T(R_align_z(np.array([0.0, 0.0, -1.0])), np.array([0.3, -0.1, 1.2]))
    P_world = np.array([0.42, -0.05, 0.0])
    P_cam = np.linalg.inv(T_world_camera) @ np.r_[P_world, 1.0]
    uv = project_points(P_cam[None, :3], CAM)[0]
    got = pixel_to_plane(uv, CAM, T_world_camera, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    assert got is not None and np.abs(got - P_world).max() < 1e-9
    up = make_T(np.eye(3), np.array([0.0, 0.0, 1.2]))  # looking up: table is behind
    assert pixel_to_plane(uv, CAM, up, np.zeros(3), np.array([0.0, 0.0, 1.0])) is None


def test_shape_errors() -> None:
    with pytest.raises(ValueError, match=r"P_camera must have shape \(N, 3\)"):
        project_points(np.zeros((4, 2)), CAM)
    with pytest.raises(ValueError, match=r"uv must have shape \(N, 2\)"):
        pixels_to_rays(np.zeros(2), CAM)
    with pytest.raises(ValueError, match=r"depth_m must have shape \(3,\)"):
        backproject(np.zeros((3, 2)), np.zeros(4), CAM)
    with pytest.raises(ValueError, match=r"xy must have shape \(N, 2\)"):
        distort_normalized(np.zeros((2, 3)), DIST)
    with pytest.raises(ValueError, match="5 finite"):
        distort_normalized(np.zeros((2, 2)), DIST[:4])
    with pytest.raises(ValueError, match=r"uv must have shape \(2,\)"):
        pixel_to_plane(np.zeros((1, 2)), CAM, np.eye(4), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match=r"T_world_camera must have shape \(4, 4\)"):
        pixel_to_plane(np.zeros(2), CAM, np.eye(3), np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match=r"plane_normal must have shape \(3,\)"):
        intersect_ray_plane(np.zeros(3), np.ones(3), np.zeros(3), np.ones(2))


def test_a_window_and_a_strided_image_keep_every_pixel_ray():
    from binpick.geometry.camera import CameraIntrinsics, crop_intrinsics, pixels_to_rays, strided_intrinsics

    intr = CameraIntrinsics(640, 480, 600.0, 610.0, 319.5, 241.0, (-0.1, 0.03, 0.001, -0.0005, 0.0))
    uv = np.array([[100.0, 50.0], [400.0, 300.0], [638.0, 2.0]])
    win = crop_intrinsics(intr, (40, 400, 90, 640))
    assert (win.width, win.height) == (550, 360)
    np.testing.assert_allclose(pixels_to_rays(uv - [90, 40], win), pixels_to_rays(uv, intr), atol=1e-12)
    half = strided_intrinsics(intr, 2)
    assert (half.width, half.height) == (320, 240)
    np.testing.assert_allclose(pixels_to_rays(uv / 2, half), pixels_to_rays(uv, intr), atol=1e-12)
    assert strided_intrinsics(intr, 1) is intr
    with pytest.raises(ValueError, match="inside"):
        crop_intrinsics(intr, (0, 481, 0, 10))
    with pytest.raises(ValueError, match="stride_px"):
        strided_intrinsics(intr, 0)
