"""``cell.yaml`` and the camera files it names: parsing, one-line errors, the calibrated models."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.cell.camera_files import read_intrinsics, read_pose, write_intrinsics, write_pose
from binpick.cell.cell_file import calibrated_models, cell_file_text, load_cell_file
from binpick.cell.description import CameraModel
from binpick.errors import CalibrationError, ConfigError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics

INTR = CameraIntrinsics(640, 480, 600.0, 601.0, 320.5, 240.5, (-0.1, 0.02, 0.001, -0.001, 0.0))


def test_intrinsics_and_pose_files_round_trip(tmp_path):
    write_intrinsics(tmp_path / "c.yaml", INTR, {"rms": 0.2})
    assert read_intrinsics(tmp_path / "c.yaml") == INTR
    T = np.eye(4)
    T[:3, 3] = (0.1, -0.2, 0.9)
    write_pose(tmp_path / "p.yaml", "T_base_camera", T)
    assert np.allclose(read_pose(tmp_path / "p.yaml"), T)
    np.savetxt(tmp_path / "p.txt", T)
    assert np.allclose(read_pose(tmp_path / "p.txt"), T)


@pytest.mark.parametrize("text, match", [
    ("%YAML:1.0\n---\nimage_width: 640\n", "no 3x3 camera_matrix"),
    ("not: [yaml", "not OpenCV FileStorage YAML"),
])
def test_bad_intrinsics_files_are_named(tmp_path, text, match):
    (tmp_path / "c.yaml").write_text(text)
    with pytest.raises(CalibrationError, match=match) as e:
        read_intrinsics(tmp_path / "c.yaml")
    assert "camera calibration" in str(e.value) and "\n" not in str(e.value)
    assert e.value.hint is not None and e.value.hint.step == "calibrate_camera"
    with pytest.raises(CalibrationError, match="does not exist"):
        read_intrinsics(tmp_path / "none.yaml")


def test_bad_poses_are_named(tmp_path):
    np.savetxt(tmp_path / "scaled.txt", np.diag([2.0, 1, 1, 1]))
    with pytest.raises(CalibrationError, match="not a rigid transform"):
        read_pose(tmp_path / "scaled.txt")
    T = np.eye(4)
    T[0, 3] = 850.0
    np.savetxt(tmp_path / "mm.txt", T)
    with pytest.raises(CalibrationError, match="metres"):
        read_pose(tmp_path / "mm.txt")


def test_cell_file_parses_and_replaces_the_calibrated_cameras(tmp_path):
    write_intrinsics(tmp_path / "o.yaml", INTR)
    T = np.eye(4)
    T[2, 3] = 1.0
    write_pose(tmp_path / "o.pose.yaml", "T_base_camera", T)
    text = cell_file_text({"overhead": {"driver": "sim", "intrinsics": "o.yaml", "pose": "o.pose.yaml",
                                        "mount": "fixed"}},
                          {"robot": {"driver": "sim", "workspace": {"lo_m": [0, -1, 0], "hi_m": [1, 1, 1]}},
                           "tool": {"kind": "suction", "cup_radius_m": 0.01}, "parts": ["cube", "meshes/a.stl"]})
    (tmp_path / "cell.yaml").write_text(text)
    cf = load_cell_file(tmp_path / "cell.yaml")
    assert cf.camera("overhead").intrinsics == (tmp_path / "o.yaml").resolve()
    assert cf.robot.workspace_lo_m == (0.0, -1.0, 0.0) and cf.tool["cup_radius_m"] == 0.01
    assert cf.parts == ("cube", str((tmp_path / "meshes/a.stl").resolve()))
    own = {"overhead": CameraModel("overhead", CameraIntrinsics(640, 480, 500, 500, 320, 240), "fixed", np.eye(4),
                                   True),
           "wrist": CameraModel("wrist", CameraIntrinsics(320, 240, 300, 300, 160, 120), "tool", np.eye(4))}
    models = calibrated_models(cf, own)
    assert models["overhead"].intrinsics == INTR and np.allclose(models["overhead"].T_mount_camera, T)
    assert models["overhead"].has_depth and models["wrist"] is own["wrist"]


@pytest.mark.parametrize("text, error, match", [
    ("cameras: {overhead: {lens: x}}", UnknownNameError, "lens"),
    ("camras: {}", UnknownNameError, "valid"),
    ("cameras: {overhead: {mount: wall}}", UnknownNameError, "fixed, tool"),
    ("robot: {workspace: {lo_m: [0, 1]}}", ConfigError, "three numbers"),
    ("cameras: [", ConfigError, "not valid YAML"),
])
def test_bad_cell_files_are_one_line_errors(tmp_path, text, error, match):
    (tmp_path / "cell.yaml").write_text(text)
    with pytest.raises(error, match=match) as e:
        load_cell_file(tmp_path / "cell.yaml")
    assert "\n" not in str(e.value)


def test_a_camera_the_cell_does_not_have_is_named(tmp_path):
    (tmp_path / "cell.yaml").write_text("cameras: {side: {driver: sim}}")
    with pytest.raises(UnknownNameError, match="side"):
        calibrated_models(load_cell_file(tmp_path / "cell.yaml"),
                          {"overhead": CameraModel("overhead", INTR, "fixed", np.eye(4))})
