"""Calibration targets on rendered views: ChArUco boards partly hidden, symmetric and asymmetric circle grids."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.calibration import TargetSpec, calibrate_camera, calibration_summary, detect_target, target_object_points
from binpick.calibration.synthetic import occluders_hiding, render_target, sample_target_poses, undistorted_rays
from binpick.errors import ConfigError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import transform_points

TRUE = CameraIntrinsics(640, 480, 620.0, 615.0, 322.0, 238.0, (-0.28, 0.09, 0.0, 0.0, 0.0))
CHARUCO = TargetSpec("charuco", 8, 6, 0.03, marker_m=0.022, dictionary="DICT_5X5_100")
HIDDEN = 0.3  # share of the board's area hidden in every view


@pytest.fixture(scope="module")
def rays() -> np.ndarray:
    return undistorted_rays(TRUE, supersample=3)


def _views(rays, spec: TargetSpec, n: int, seed: int, hidden: float = 0.0):
    rng = np.random.default_rng(seed)
    poses = sample_target_poses(n, spec, [(TRUE, np.eye(4))], rng)
    occluders = [occluders_hiding(spec, hidden, rng) if hidden else () for _ in poses]
    images = [render_target(rays, T, spec, noise_sigma=2.0, rng=rng, occluders_m=o) for T, o in zip(poses, occluders)]
    return poses, images


def _focal_error(cal) -> float:
    return max(abs(cal.intrinsics.fx / TRUE.fx - 1), abs(cal.intrinsics.fy / TRUE.fy - 1))


def test_target_spec_checks_its_values():
    with pytest.raises(UnknownNameError, match="unknown calibration target 'dots'"):
        TargetSpec("dots", 4, 11, 0.02)
    with pytest.raises(ConfigError, match="needs marker_m"):
        TargetSpec("charuco", 8, 6, 0.03)
    with pytest.raises(UnknownNameError, match="unknown ArUco dictionary 'DICT_9X9_1'"):
        TargetSpec("charuco", 8, 6, 0.03, 0.02, "DICT_9X9_1")
    with pytest.raises(ConfigError, match="pick a larger dictionary"):
        TargetSpec("charuco", 12, 10, 0.03, 0.02, "DICT_4X4_50")
    assert CHARUCO.point_count == 35 and target_object_points(CHARUCO).shape == (35, 3)
    ac = target_object_points(TargetSpec("acircles", 4, 11, 0.02))
    assert np.allclose(ac[1], (0.04, 0.0, 0.0)) and np.allclose(ac[4], (0.02, 0.02, 0.0))


def test_charuco_detection_keeps_the_unhidden_corners(rays):
    poses, images = _views(rays, CHARUCO, 3, seed=5, hidden=HIDDEN)
    for T, img in zip(poses, images):
        det, why = detect_target(img, CHARUCO)
        assert det is not None, why
        assert 6 <= len(det.ids) < CHARUCO.point_count and np.all(np.diff(det.ids) > 0)
        truth = project_points(transform_points(T, det.object_points_m), TRUE)
        err = np.linalg.norm(det.image_points_px - truth, axis=1)
        print(f"charuco: {len(det.ids)} of {CHARUCO.point_count} corners, error mean {err.mean():.3f} "
              f"max {err.max():.3f} px")
        assert err.max() < 0.6
    blank, why = detect_target(np.full((480, 640), 200, np.uint8), CHARUCO)
    assert blank is None and "0 corner(s) found" in why


def test_charuco_with_30_percent_hidden_calibrates_within_half_a_percent(rays):
    _, images = _views(rays, CHARUCO, 12, seed=7, hidden=HIDDEN)
    cal = calibrate_camera(images, CHARUCO, draws=0)
    counts = [len(c) for c in cal.corners_px]
    s = calibration_summary(cal)
    print(f"charuco {HIDDEN:.0%} hidden: {cal.views_used} views ({cal.views_skipped} skipped), corners per view "
          f"{min(counts)}–{max(counts)} of {CHARUCO.point_count}; fx {cal.intrinsics.fx:.2f} fy "
          f"{cal.intrinsics.fy:.2f} (true {TRUE.fx}, {TRUE.fy}), focal error {100 * _focal_error(cal):.3f} %, "
          f"k1 {cal.intrinsics.dist[0]:+.4f} (true {TRUE.dist[0]}), rms {cal.rms_px:.3f} px")
    assert cal.views_used >= 10 and max(counts) < CHARUCO.point_count
    assert _focal_error(cal) < 0.005
    assert s["target"] == {"kind": "charuco", "cols": 8, "rows": 6, "pitch_m": 0.03, "marker_m": 0.022,
                           "dictionary": "DICT_5X5_100"}
    assert len(cal.point_ids) == cal.views_used and all(len(i) == n for i, n in zip(cal.point_ids, counts))


@pytest.mark.parametrize("spec", [TargetSpec("circles", 7, 5, 0.035), TargetSpec("acircles", 4, 11, 0.02)],
                         ids=["circles", "acircles"])
def test_circle_grids_calibrate(rays, spec):
    _, images = _views(rays, spec, 10, seed=11)
    cal = calibrate_camera(images, spec, draws=0)
    print(f"{spec.kind}: {cal.views_used} views, fx {cal.intrinsics.fx:.2f} fy {cal.intrinsics.fy:.2f}, focal "
          f"error {100 * _focal_error(cal):.3f} %, k1 {cal.intrinsics.dist[0]:+.4f}, rms {cal.rms_px:.3f} px")
    assert cal.views_used == 10
    assert _focal_error(cal) < 0.01
    assert abs(cal.intrinsics.cx - TRUE.cx) < 4.0 and abs(cal.intrinsics.cy - TRUE.cy) < 4.0
    assert cal.rms_px < 0.5


def test_charuco_stereo_matches_the_corners_seen_in_both_images(rays):
    from binpick.calibration import calibrate_stereo
    from binpick.geometry.transforms import make_T, rotation_about_axis, rotation_angle_between

    T_right_left = make_T(rotation_about_axis(np.array([0.0, 1.0, 0.0]), np.deg2rad(-3.0)), [-0.06, 0.001, 0.002])
    rng = np.random.default_rng(13)
    poses = sample_target_poses(8, CHARUCO, [(TRUE, np.eye(4)), (TRUE, T_right_left)], rng)
    occluders = [occluders_hiding(CHARUCO, 0.2, rng) for _ in poses]  # the same occluders seen by both cameras
    left = [render_target(rays, T, CHARUCO, noise_sigma=2.0, rng=rng, occluders_m=o) for T, o in zip(poses, occluders)]
    right = [render_target(rays, T_right_left @ T, CHARUCO, noise_sigma=2.0, rng=rng, occluders_m=o)
             for T, o in zip(poses, occluders)]
    st = calibrate_stereo(left, right, CHARUCO, None, TRUE, TRUE, draws=10, floor_distance_m=0.5)
    true_baseline = float(np.linalg.norm(T_right_left[:3, 3]))
    fe = st.report.floor_error
    print(f"charuco stereo: {len(st.used)} pairs, baseline {1e3 * st.baseline_m:.3f} mm (true "
          f"{1e3 * true_baseline:.3f}), rms {st.rms_px:.3f} px, expected error at 0.5 m {fe.mean_mm:.3f} mm")
    assert len(st.used) + len(st.skipped) == 8 and len(st.used) >= 6
    assert abs(st.baseline_m - true_baseline) < 1e-3
    assert rotation_angle_between(st.R, T_right_left[:3, :3]) < np.deg2rad(0.2)
    assert len(st.report.per_view) == len(st.used) and fe.mean_mm > 0
