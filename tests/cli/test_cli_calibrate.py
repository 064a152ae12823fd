"""`binpick calibrate camera` on real webcam views and on the cell's photos."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

WEBCAM = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "webcam-chessboard"


def _binpick(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "binpick.cli.main", *args], capture_output=True, text=True,
                          timeout=600)


@pytest.mark.skipif(not WEBCAM.is_dir(), reason="shared webcam chessboard data not present")
def test_calibrate_camera_on_real_webcam_views_matches_plain_opencv(tmp_path):
    r = _binpick("calibrate", "camera", "--images", str(WEBCAM), "--pattern", "*.jpg", "--board", "7x7",
                 "--square", "0.025", "--out", str(tmp_path / "cam.yaml"), "--json", str(tmp_path / "cam.json"))
    assert r.returncode == 0, r.stderr
    got = json.loads((tmp_path / "cam.json").read_text())
    assert {"rms", "fx", "fy", "cx", "cy", "dist", "k1_lsq", "k2_lsq"} <= set(got)
    assert got["rms"] < 1.0 and len(got["dist"]) == 5
    fs = cv2.FileStorage(str(tmp_path / "cam.yaml"), cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    fs.release()
    # a plain OpenCV run on the same photos
    obj = np.zeros((49, 3), np.float32)
    obj[:, :2] = np.mgrid[0:7, 0:7].T.reshape(-1, 2) * 0.025
    ops, ips = [], []
    for p in sorted(WEBCAM.glob("*.jpg")):
        g = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        ok, c = cv2.findChessboardCorners(g, (7, 7))
        if ok:
            c = cv2.cornerSubPix(g, c, (11, 11), (-1, -1), (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-3))
            ops.append(obj)
            ips.append(c)
    rms, K_cv, *_ = cv2.calibrateCamera(ops, ips, g.shape[::-1], None, None)
    np.testing.assert_allclose(K, np.asarray(K_cv), rtol=0.02)  # same photos, same model: within 2 %
    assert abs(got["rms"] - rms) < 0.2


def test_calibrate_reports_a_missing_folder_in_one_line(tmp_path):
    r = _binpick("calibrate", "camera", "--images", str(tmp_path / "nope"), "--out", str(tmp_path / "c.yaml"))
    assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1 and "nope" in r.stderr
