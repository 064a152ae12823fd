"""Calibration on rendered checkerboards with a known camera, stereo rig and hand–eye pose."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.calibration import (
    calibrate_camera,
    calibrate_eye_to_hand,
    calibrate_hand_eye,
    calibrate_stereo,
    calibration_summary,
)
from binpick.calibration.synthetic import render_board, sample_board_poses, undistorted_rays
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import compose, invert_T, make_T, rotation_about_axis, rotation_angle_between

BOARD = (9, 6)  # one even, one odd count: the corner order (and board pose) is unambiguous
SQUARE_M = 0.03
TRUE = CameraIntrinsics(640, 480, 620.0, 615.0, 322.0, 238.0, (-0.28, 0.09, 0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def rays() -> np.ndarray:
    return undistorted_rays(TRUE, supersample=3)


def _render(rays: np.ndarray, poses: list[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
    return [render_board(rays, T, BOARD, SQUARE_M, supersample=3, noise_sigma=2.0, rng=rng) for T in poses]


@pytest.fixture(scope="module")
def mono(rays):
    rng = np.random.default_rng(1)
    poses = sample_board_poses(12, BOARD, SQUARE_M, [(TRUE, np.eye(4))], rng)
    cal = calibrate_camera(_render(rays, poses, rng), BOARD, SQUARE_M)
    return cal, poses


def test_mono_recovers_intrinsics(mono):
    cal, poses = mono
    got = cal.intrinsics
    s = calibration_summary(cal)
    print(f"synthetic truth fx={TRUE.fx} fy={TRUE.fy} k1={TRUE.dist[0]} k2={TRUE.dist[1]}; got {s}")
    assert cal.views_used == 12 and cal.views_skipped == 0
    assert abs(got.fx / TRUE.fx - 1) < 0.005 and abs(got.fy / TRUE.fy - 1) < 0.005
    assert abs(got.cx - TRUE.cx) < 2.0 and abs(got.cy - TRUE.cy) < 2.0
    assert abs(got.dist[0] - TRUE.dist[0]) < 0.02
    assert cal.rms_px < 0.5
    assert abs(cal.k1_lsq - TRUE.dist[0]) < 0.03
    assert abs(cal.k2_lsq - TRUE.dist[1]) < 0.05
    for T_est, T_true in zip(cal.T_camera_board, poses):
        assert np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]) < 2e-3
        assert rotation_angle_between(T_est[:3, :3], T_true[:3, :3]) < np.deg2rad(0.5)


def test_stereo_baseline(mono, rays):
    cal, _ = mono
    rng = np.random.default_rng(2)
    T_right_left = make_T(rotation_about_axis(np.array([0.0, 1.0, 0.0]), np.deg2rad(-3.0)), [-0.06, 0.001, 0.002])
    poses = sample_board_poses(8, BOARD, SQUARE_M, [(TRUE, np.eye(4)), (TRUE, T_right_left)], rng)
    left = _render(rays, poses, rng)
    right = _render(rays, [T_right_left @ T for T in poses], rng)
    left.append(np.full((480, 640), 128, np.uint8))  # a pair where the left view misses the board
    right.append(right[0])
    st = calibrate_stereo(left, right, BOARD, SQUARE_M, cal, cal)
    true_baseline = float(np.linalg.norm(T_right_left[:3, 3]))
    print(f"stereo baseline true {true_baseline * 1e3:.3f} mm, got {st.baseline_m * 1e3:.3f} mm, "
          f"rms {st.rms_px:.3f} px")
    assert abs(st.baseline_m - true_baseline) < 1e-3
    assert rotation_angle_between(st.R, T_right_left[:3, :3]) < np.deg2rad(0.2)
    assert len(st.used) == 8 and len(st.skipped) == 1 and "left: 9x6 board not found" in st.skipped[0].reason
    assert st.rms_px < 0.5
    assert np.allclose(st.T_right_left[:3, 3], st.t)


@pytest.fixture(scope="module")
def hand_eye_views(rays):
    rng = np.random.default_rng(3)
    poses = sample_board_poses(10, BOARD, SQUARE_M, [(TRUE, np.eye(4))], rng, tilt_deg=(15.0, 40.0))
    return poses, _render(rays, poses, rng)


def test_hand_eye_eye_in_hand(mono, hand_eye_views):
    cal, _ = mono
    T_camera_board, images = hand_eye_views
    X = make_T(rotation_about_axis(np.array([0.2, 0.1, 1.0]), 0.3), [0.03, -0.02, 0.08])  # true T_tool_camera
    T_base_board = make_T(np.diag([1.0, -1.0, -1.0]), [0.5, 0.1, 0.0])
    tools = [compose(T_base_board, invert_T(T), invert_T(X)) for T in T_camera_board]
    he = calibrate_hand_eye(tools, images, BOARD, SQUARE_M, cal)
    err_mm = np.linalg.norm(he.T_tool_camera[:3, 3] - X[:3, 3]) * 1e3
    print(f"hand-eye ({he.method}) translation error {err_mm:.3f} mm, max residual "
          f"{max(he.residual_translation_m) * 1e3:.3f} mm")
    assert err_mm < 2.0
    assert rotation_angle_between(he.T_tool_camera[:3, :3], X[:3, :3]) < np.deg2rad(0.5)
    assert np.linalg.norm(he.T_fixed_board[:3, 3] - T_base_board[:3, 3]) < 3e-3
    assert len(he.used) == 10 and max(he.residual_translation_m) < 3e-3


def test_hand_eye_eye_to_hand(mono, hand_eye_views):
    cal, _ = mono
    T_camera_board, images = hand_eye_views
    T_base_camera = make_T(rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.pi - 0.2), [0.4, 0.0, 0.8])
    T_tool_board = make_T(rotation_about_axis(np.array([0.0, 0.0, 1.0]), 0.5), [0.01, 0.02, 0.05])
    tools = [compose(T_base_camera, T, invert_T(T_tool_board)) for T in T_camera_board]
    he = calibrate_eye_to_hand(tools, images, BOARD, SQUARE_M, cal.intrinsics, method="tsai")
    err_mm = np.linalg.norm(he.T_base_camera[:3, 3] - T_base_camera[:3, 3]) * 1e3
    print(f"eye-to-hand translation error {err_mm:.3f} mm")
    assert err_mm < 2.0
    assert np.linalg.norm(he.T_fixed_board[:3, 3] - T_tool_board[:3, 3]) < 3e-3
