"""OpenCV's own stereo sample (13 pairs, 640×480, 9×6 inner corners): binpick beside plain OpenCV.

binpick's left-camera calibration reprojects no worse than the plain tutorial
pipeline (``findChessboardCorners`` + 11×11 ``cornerSubPix`` + ``calibrateCamera``:
fx ≈ 536, RMS ≈ 0.41 px), with fx within 1 % of it; after ``calibrate_stereo``
and ``cv2.stereoRectify`` the matched corners of the two images lie on the same
row to 0.5 px on average.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from binpick.calibration import (
    BoardView,
    board_object_points,
    calibrate_camera,
    calibrate_camera_from_views,
    calibrate_stereo,
)

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "opencv-stereo"
BOARD = (9, 6)
SQUARE_M = 0.025  # not published; it scales only the translations


@pytest.fixture(scope="module")
def files() -> tuple[list[Path], list[Path]]:
    left, right = sorted(DATA.glob("left*.jpg")), sorted(DATA.glob("right*.jpg"))
    if not left or len(left) != len(right):
        pytest.skip(f"OpenCV's stereo sample images not found in {DATA}")
    return left, right


@pytest.fixture(scope="module")
def cals(files):
    left, right = files
    t0 = time.perf_counter()
    lc = calibrate_camera(left, BOARD, SQUARE_M, draws=0)
    rc = calibrate_camera(right, BOARD, SQUARE_M, draws=0)
    print(f"binpick calibrated both cameras in {time.perf_counter() - t0:.1f} s")
    return lc, rc


def _plain_opencv(paths: list[Path]) -> tuple[float, np.ndarray]:
    obj = board_object_points(*BOARD, SQUARE_M).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    img_pts, size = [], None
    for p in paths:
        gray = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        size = gray.shape[::-1]
        ok, corners = cv2.findChessboardCorners(gray, BOARD, None)
        assert ok, p
        img_pts.append(cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), crit))
    rms, K, *_ = cv2.calibrateCamera([obj] * len(img_pts), img_pts, size, None, None)
    return float(rms), K


def test_left_camera_no_worse_than_plain_opencv(files, cals):
    left, _ = files
    lc, _ = cals
    rms_cv, K_cv = _plain_opencv(left)
    print(f"left camera: binpick rms {lc.rms_px:.4f} px fx {lc.intrinsics.fx:.3f} fy {lc.intrinsics.fy:.3f}; "
          f"plain OpenCV rms {rms_cv:.4f} px fx {K_cv[0, 0]:.3f} fy {K_cv[1, 1]:.3f}")
    assert lc.views_used == len(left) == 13 and not lc.report.dropped
    assert lc.rms_px <= rms_cv
    assert abs(lc.intrinsics.fx / K_cv[0, 0] - 1) < 0.01
    assert abs(lc.intrinsics.fy / K_cv[1, 1] - 1) < 0.01


def test_rectified_rows_agree(files, cals):
    left, right = files
    lc, rc = cals
    st = calibrate_stereo(left, right, BOARD, SQUARE_M, lc, rc, draws=0)
    assert len(st.used) == 13 and not st.skipped
    Kl, Dl = lc.intrinsics.K, np.asarray(lc.intrinsics.dist)
    Kr, Dr = rc.intrinsics.K, np.asarray(rc.intrinsics.dist)
    R1, R2, P1, P2, *_ = cv2.stereoRectify(Kl, Dl, Kr, Dr, (lc.intrinsics.width, lc.intrinsics.height), st.R,
                                           st.t.reshape(3, 1))
    dy = []
    for cl, cr in zip(lc.corners_px, rc.corners_px):  # both used all 13 views in the same order
        ul = cv2.undistortPoints(cl.reshape(-1, 1, 2), Kl, Dl, R=R1, P=P1).reshape(-1, 2)
        ur = cv2.undistortPoints(cr.reshape(-1, 1, 2), Kr, Dr, R=R2, P=P2).reshape(-1, 2)
        dy.append(np.abs(ul[:, 1] - ur[:, 1]))
    dy = np.concatenate(dy)
    print(f"stereo rms {st.rms_px:.4f} px, baseline {st.baseline_m / SQUARE_M:.3f} squares; rectified row "
          f"disagreement mean {dy.mean():.4f} px, 95 % {np.percentile(dy, 95):.4f} px, max {dy.max():.4f} px over "
          f"{dy.size} corners")
    assert dy.mean() <= 0.5 and np.percentile(dy, 95) <= 0.5


def test_bootstrap_of_the_13_views_gives_an_expected_floor_error(cals):
    lc, _ = cals
    size = (lc.intrinsics.width, lc.intrinsics.height)
    views = [BoardView(i, name, c, size) for i, (name, c) in enumerate(zip(lc.used, lc.corners_px))]
    t0 = time.perf_counter()
    cal = calibrate_camera_from_views(views, BOARD, SQUARE_M, draws=20, floor_distance_m=1.0)
    took = time.perf_counter() - t0
    fe = cal.report.floor_error
    print(f"left camera, 13 views, 20 bootstrap draws in {took:.2f} s: expected error at 1 m (square "
          f"{SQUARE_M} m assumed) mean {fe.mean_mm:.3f} mm, p95 {fe.p95_mm:.3f} mm")
    assert fe.draws == 20 and 0.0 < fe.mean_mm <= fe.p95_mm < np.inf
