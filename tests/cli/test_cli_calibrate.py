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


# --- synthetic views: a ChArUco board partly hidden, and a board held by the tool before a fixed camera ---

TRUE_K = (620.0, 615.0, 322.0, 238.0)


def _camera():
    from binpick.geometry.camera import CameraIntrinsics

    return CameraIntrinsics(640, 480, *TRUE_K, (-0.28, 0.09, 0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def rays() -> np.ndarray:
    from binpick.calibration.synthetic import undistorted_rays

    return undistorted_rays(_camera(), 3)


def test_calibrate_camera_with_a_partly_hidden_charuco_board(tmp_path, rays):
    from binpick.calibration import TargetSpec
    from binpick.calibration.synthetic import occluders_hiding, render_target, sample_target_poses

    spec = TargetSpec("charuco", 8, 6, 0.03, marker_m=0.022, dictionary="DICT_5X5_100")
    intr, rng = _camera(), np.random.default_rng(21)
    for i, T in enumerate(sample_target_poses(10, spec, [(intr, np.eye(4))], rng)):
        img = render_target(rays, T, spec, noise_sigma=2.0, rng=rng, occluders_m=occluders_hiding(spec, 0.3, rng))
        cv2.imwrite(str(tmp_path / f"view{i:02d}.png"), img)
    r = _binpick("calibrate", "camera", "--images", str(tmp_path), "--pattern", "view*.png", "--target", "charuco",
                 "--board", "8x6", "--square", "0.03", "--marker", "0.022", "--dictionary", "DICT_5X5_100",
                 "--draws", "10", "--floor-distance", "0.5", "--out", str(tmp_path / "cam.yaml"),
                 "--json", str(tmp_path / "cam.json"))
    assert r.returncode == 0, r.stderr
    got = json.loads((tmp_path / "cam.json").read_text())
    print(r.stdout.strip())
    assert got["views_used"] == 10 and got["target"]["kind"] == "charuco"
    assert abs(got["fx"] / TRUE_K[0] - 1) < 0.005 and abs(got["fy"] / TRUE_K[1] - 1) < 0.005
    rep = got["report"]
    assert len(rep["per_view"]) == 10 and rep["dropped"] == [] and rep["floor_distance_m"] == 0.5
    assert rep["expected_floor_error_mm"]["mean"] > 0 and "expected error at 0.50 m" in r.stdout
    no_marker = _binpick("calibrate", "camera", "--images", str(tmp_path), "--target", "charuco",
                         "--out", str(tmp_path / "c.yaml"))
    assert no_marker.returncode != 0 and len(no_marker.stderr.strip().splitlines()) == 1
    assert "--marker" in no_marker.stderr


def test_calibrate_handeye_eye_to_hand_recovers_the_fixed_camera(tmp_path, rays):
    from binpick.calibration.synthetic import render_board, sample_board_poses
    from binpick.geometry.transforms import compose, invert_T, make_T, rotation_about_axis, rotation_angle_between

    board, square = (9, 6), 0.03
    intr, rng = _camera(), np.random.default_rng(22)
    T_camera_board = sample_board_poses(10, board, square, [(intr, np.eye(4))], rng, tilt_deg=(15.0, 40.0))
    T_base_camera = make_T(rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.pi - 0.2), [0.4, 0.0, 0.8])
    T_tool_board = make_T(rotation_about_axis(np.array([0.0, 0.0, 1.0]), 0.5), [0.01, 0.02, 0.05])  # unknown to it
    tools = [compose(T_base_camera, T, invert_T(T_tool_board)) for T in T_camera_board]
    for i, T in enumerate(T_camera_board):
        cv2.imwrite(str(tmp_path / f"view{i:02d}.png"), render_board(rays, T, board, square, 3, noise_sigma=2.0, rng=rng))
    (tmp_path / "poses.json").write_text(json.dumps({"T_base_tool": [T.tolist() for T in tools]}))
    common = ["--images", str(tmp_path), "--pattern", "view*.png", "--board", "9x6", "--square", str(square)]
    r = _binpick("calibrate", "camera", *common, "--fix-k3", "--draws", "0", "--out", str(tmp_path / "cam.yaml"))
    assert r.returncode == 0, r.stderr
    r = _binpick("calibrate", "handeye", *common, "--mode", "eye-to-hand", "--camera", str(tmp_path / "cam.yaml"),
                 "--poses", str(tmp_path / "poses.json"), "--draws", "10", "--json", str(tmp_path / "he.json"),
                 "--out", str(tmp_path / "overhead.pose.yaml"))
    assert r.returncode == 0, r.stderr
    print(r.stdout.strip())
    from binpick.cell.camera_files import read_pose

    pose_file = read_pose(tmp_path / "overhead.pose.yaml", "T_base_camera")  # the pose file cell.yaml names
    got = json.loads((tmp_path / "he.json").read_text())
    assert "T_tool_camera" not in got and got["frame"] == "T_base_camera" and got["mode"] == "eye-to-hand"
    T = np.asarray(got["T_base_camera"])
    np.testing.assert_allclose(pose_file, T, atol=1e-9)
    err_mm = 1e3 * np.linalg.norm(T[:3, 3] - T_base_camera[:3, 3])
    print(f"eye-to-hand via the CLI: T_base_camera translation error {err_mm:.3f} mm, rotation error "
          f"{np.rad2deg(rotation_angle_between(T[:3, :3], T_base_camera[:3, :3])):.4f} deg")
    assert err_mm < 2.0 and rotation_angle_between(T[:3, :3], T_base_camera[:3, :3]) < np.deg2rad(0.2)
    rep = got["report"]
    assert len(rep["per_view"]) == 10 and {"translation_mm", "rotation_deg", "rms_px"} <= set(rep["per_view"][0])
    assert 0 < rep["expected_floor_error_mm"]["mean"] < 2.0 and 0.3 < rep["floor_distance_m"] < 0.6
    bad = _binpick("calibrate", "handeye", *common, "--mode", "eye-on-hand", "--poses", str(tmp_path / "poses.json"))
    assert bad.returncode != 0 and "unknown hand-eye mode 'eye-on-hand'" in bad.stderr
