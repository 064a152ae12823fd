"""Calibration of 19 real webcam views (7x7 inner corners) beside a plain OpenCV run."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from binpick.calibration import board_object_points, calibrate_camera, calibration_summary

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "webcam-chessboard"
SQUARE_M = 0.025  # not documented in the data's README; it scales only the poses


@pytest.fixture(scope="module")
def paths() -> list[Path]:
    found = sorted(DATA.glob("left*.jpg"))
    if not found:
        pytest.skip(f"real webcam checkerboard photos not found in {DATA}")
    return found


def test_real_webcam_matches_plain_opencv(paths):
    cal = calibrate_camera(paths, board=(7, 7), square_m=SQUARE_M)
    s = calibration_summary(cal)
    intr = cal.intrinsics
    print(f"real webcam: fx={intr.fx:.3f} fy={intr.fy:.3f} cx={intr.cx:.3f} cy={intr.cy:.3f} "
          f"k1={intr.dist[0]:.5f} k2={intr.dist[1]:.5f} dist={np.round(intr.dist, 5).tolist()} "
          f"k1_lsq={cal.k1_lsq:.5f} k2_lsq={cal.k2_lsq:.5f} rms={cal.rms_px:.4f} px "
          f"views {s['views_used']} used / {s['views_skipped']} skipped")
    assert cal.views_used == len(paths) and cal.views_skipped == 0
    assert cal.rms_px < 1.0
    assert np.isfinite(cal.k1_lsq) and np.isfinite(cal.k2_lsq)

    # Plain OpenCV on the same corners gives the same K and dist.
    obj = board_object_points(7, 7, SQUARE_M).astype(np.float32)
    img_pts = [c.astype(np.float32).reshape(-1, 1, 2) for c in cal.corners_px]
    rms, K, dist, _, _ = cv2.calibrateCamera([obj] * len(img_pts), img_pts, (intr.width, intr.height), None, None)
    assert np.allclose(intr.K, K, rtol=1e-6, atol=0.0)
    assert np.allclose(intr.dist, np.ravel(dist)[:5], rtol=1e-6, atol=1e-9)
    assert abs(rms - cal.rms_px) < 1e-9

    # The tutorial pipeline (findChessboardCorners + cornerSubPix 11x11) lands at the same calibration.
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    plain = []
    for p in paths:
        gray = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        ok, corners = cv2.findChessboardCorners(gray, (7, 7), None)
        assert ok, p
        plain.append(cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), crit))
    rms_p, K_p, _, _, _ = cv2.calibrateCamera([obj] * len(plain), plain, gray.shape[::-1], None, None)
    print(f"plain OpenCV (11x11 window): fx={K_p[0, 0]:.3f} fy={K_p[1, 1]:.3f} rms={rms_p:.4f} px")
    assert rms_p < 1.0
    assert abs(K_p[0, 0] / intr.fx - 1) < 0.01 and abs(K_p[1, 1] / intr.fy - 1) < 0.01
