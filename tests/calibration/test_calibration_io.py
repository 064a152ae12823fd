"""Calibration files, skipped photos, too few views, the JSON summary and eq. (3)–(5)."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from binpick.calibration import (
    CameraCalibration,
    board_object_points,
    calibrate_camera,
    calibration_summary,
    find_board_corners,
    load_calibration,
    load_intrinsics,
    radial_k1k2_lsq,
    save_calibration,
)
from binpick.calibration.synthetic import render_board, sample_board_poses, undistorted_rays
from binpick.errors import CalibrationError, StepHint
from binpick.geometry.camera import CameraIntrinsics, distort_normalized

SMALL = CameraIntrinsics(320, 240, 300.0, 300.0, 160.0, 120.0, (-0.2, 0.05, 0.0, 0.0, 0.0))
BOARD = (9, 6)
SQUARE_M = 0.02


@pytest.fixture(scope="module")
def small_views() -> list[np.ndarray]:
    rays = undistorted_rays(SMALL, supersample=2)
    rng = np.random.default_rng(5)
    poses = sample_board_poses(4, BOARD, SQUARE_M, [(SMALL, np.eye(4))], rng, distance_m=(0.3, 0.4))
    return [render_board(rays, T, BOARD, SQUARE_M, supersample=2, noise_sigma=1.0, rng=rng) for T in poses]


def _fake_calibration() -> CameraCalibration:
    intr = CameraIntrinsics(640, 480, 612.5, 611.25, 320.125, 239.75, (-0.21, 0.07, 1e-4, -2e-4, 0.01))
    return CameraCalibration(intr, 0.321, (np.eye(4),), ("a.png",), (), (np.zeros((49, 2)),), (0.321,),
                             -0.2, 0.05, (7, 7), 0.025)


def test_yaml_round_trip_is_opencv_filestorage(tmp_path):
    cal = _fake_calibration()
    path = save_calibration(tmp_path / "sub" / "camera.yaml", cal)
    assert not [p for p in path.parent.iterdir() if p.name != "camera.yaml"]  # no temp file left behind
    back = load_calibration(path)
    assert back.intrinsics == cal.intrinsics
    assert back.rms_px == pytest.approx(0.321) and back.k1_lsq == pytest.approx(-0.2)
    assert load_intrinsics(path) == cal.intrinsics
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)  # what any OpenCV program sees
    assert np.allclose(fs.getNode("camera_matrix").mat(), cal.intrinsics.K)
    assert np.allclose(fs.getNode("distortion_coefficients").mat().ravel(), cal.intrinsics.dist)
    assert int(fs.getNode("image_width").real()) == 640 and int(fs.getNode("image_height").real()) == 480
    assert fs.getNode("rms").real() == pytest.approx(0.321)
    fs.release()


def test_missing_or_corrupt_calibration_file(tmp_path):
    with pytest.raises(CalibrationError, match=r"no calibration at .*nope\.yaml; calibrate the camera from") as e:
        load_calibration(tmp_path / "nope.yaml")
    assert e.value.hint == StepHint("calibrate_camera", (("out", str(tmp_path / "nope.yaml")),))
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\n[[[ not yaml")
    with pytest.raises(CalibrationError, match="not OpenCV FileStorage YAML"):
        load_calibration(bad)
    partial = tmp_path / "partial.yaml"
    partial.write_text("%YAML:1.0\n---\nrms: 0.5\n")
    with pytest.raises(CalibrationError, match="lacks camera_matrix"):
        load_calibration(partial)
    with pytest.raises(CalibrationError, match=r"\.yaml or \.yml"):
        save_calibration(tmp_path / "camera.json", _fake_calibration())


def test_bad_photos_are_skipped_and_counted(tmp_path, small_views):
    paths = []
    for i, img in enumerate(small_views):
        p = tmp_path / f"view{i}.png"
        cv2.imwrite(str(p), img)
        paths.append(p)
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((240, 320), 200, np.uint8))
    other_size = tmp_path / "big.png"
    cv2.imwrite(str(other_size), cv2.resize(small_views[0], (640, 480)))
    cal = calibrate_camera([corrupt, *paths, blank, tmp_path / "missing.png", other_size], BOARD, SQUARE_M)
    assert cal.views_used == 4 and cal.views_skipped == 4
    reasons = {s.name.rsplit("/", 1)[-1]: s.reason for s in cal.skipped}
    assert reasons["corrupt.png"].startswith("unreadable image")
    assert reasons["blank.png"] == "9x6 board not found"
    assert reasons["missing.png"] == "file not found"
    assert reasons["big.png"].startswith("size 640x480 differs")
    summary = calibration_summary(cal)
    assert set(summary) == {"rms", "fx", "fy", "cx", "cy", "dist", "k1_lsq", "k2_lsq", "views_used", "views_skipped",
                            "target", "report"}
    assert summary["views_used"] == 4 and summary["views_skipped"] == 4 and len(summary["dist"]) == 5
    json.dumps(summary)


def test_too_few_views_raises(small_views):
    blank = np.full((240, 320), 200, np.uint8)
    with pytest.raises(CalibrationError, match=r"only 2 usable board view\(s\) \(1 skipped\), need at least 3"):
        calibrate_camera([small_views[0], blank, small_views[1]], BOARD, SQUARE_M)
    with pytest.raises(CalibrationError, match="no calibration photos"):
        calibrate_camera([], BOARD, SQUARE_M)


def test_find_board_corners_order_and_none(small_views):
    corners = find_board_corners(small_views[0], BOARD)
    assert corners is not None and corners.shape == (54, 2)
    assert find_board_corners(np.zeros((240, 320, 3), np.uint8), BOARD) is None
    obj = board_object_points(9, 6, 0.02)
    assert obj.shape == (54, 3) and np.allclose(obj[1], (0.02, 0, 0)) and np.allclose(obj[9], (0, 0.02, 0))
    with pytest.raises(ValueError, match="square_m"):
        board_object_points(9, 6, 0.0)


def test_radial_lsq_recovers_exact_k1_k2():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.6, 0.6, size=(500, 2))
    xy_d = distort_normalized(xy, (-0.25, 0.08, 0.0, 0.0, 0.0))
    k1, k2 = radial_k1k2_lsq(xy, xy_d)
    assert k1 == pytest.approx(-0.25, abs=1e-10) and k2 == pytest.approx(0.08, abs=1e-10)
    with pytest.raises(CalibrationError, match="cannot fit k1, k2"):
        radial_k1k2_lsq(np.zeros((5, 2)), np.zeros((5, 2)))
