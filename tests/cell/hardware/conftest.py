"""A hardware cell on files: a fixed RGB-D camera replayed from frame folders, a colour camera on the tool
read by OpenCV from a video file, a dry-run UR, and the ``cell.yaml`` that names them."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from binpick.cell.camera_files import write_intrinsics, write_pose
from binpick.cell.frame_folder import write_frame_folder
from binpick.cell.interface import Frame
from binpick.geometry.camera import CameraIntrinsics

W, H = 160, 120
FLOOR_Z = 0.02
BIN = {"center_xy_m": [0.5, 0.0], "inner_size_m": [0.3, 0.2], "floor_z_m": FLOOR_Z, "rim_z_m": 0.12}
TRAY = {"center_xy_m": [0.2, 0.4], "inner_size_m": [0.2, 0.12], "floor_z_m": 0.01, "rim_z_m": 0.06}
OVERHEAD = CameraIntrinsics(W, H, 150.0, 150.0, 79.5, 59.5)
WRIST = CameraIntrinsics(W, H, 120.0, 120.0, 80.0, 60.0, (0.01, 0.0, 0.0, 0.0, 0.0))


def down_T(p):
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = p
    return T


T_BASE_OVERHEAD = down_T([0.5, 0.0, 1.0])
T_TOOL_WRIST = np.eye(4)
T_TOOL_WRIST[:3, 3] = [0.0, 0.05, -0.2]


def seal_on_floor(input_id, pose, outputs):
    """The vacuum switch (tool input 16) reads sealed with the valve open and the lip on the bin floor."""
    return input_id == 16 and outputs.get(("tool", 0), False) and pose[2] <= FLOOR_Z + 1e-4


def overhead_frame(with_part: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``(rgb, depth_m)`` of the overhead camera, 1 m up looking down at the bin floor, with or without an 8 cm
    block (30 x 20 px) on it; the top rows are a hole."""
    rgb = np.full((H, W, 3), 90, np.uint8)
    depth = np.full((H, W), 1.0 - FLOOR_Z, np.float32)
    if with_part:
        depth[50:70, 65:95] = 0.9
        rgb[50:70, 65:95] = (200, 150, 60)
    depth[:3] = 0.0
    return rgb, depth


def write_hardware_files(root: Path, robot: str = "ur", empty_frames: int = 0, part_frames: int = 3) -> Path:
    """Frame folders (``empty_frames`` of the empty bin, then ``part_frames`` with a block), a video file,
    calibration files and ``cell.yaml`` under ``root``; returns the cell file."""
    import yaml

    for i in range(empty_frames + part_frames):
        rgb, depth = overhead_frame(i >= empty_frames)
        write_frame_folder(root / "frames" / f"{i:03d}", Frame("overhead", rgb, depth, OVERHEAD, T_BASE_OVERHEAD,
                                                             float(i)))
    video = cv2.VideoWriter(str(root / "wrist.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10, (W, H))
    for i in range(4):
        video.write(np.full((H, W, 3), 40 * i, np.uint8))
    video.release()
    write_intrinsics(root / "overhead.yaml", OVERHEAD)
    write_intrinsics(root / "wrist.yaml", WRIST)
    write_pose(root / "overhead.pose.yaml", "T_base_camera", T_BASE_OVERHEAD)
    write_pose(root / "wrist.pose.yaml", "T_tool_camera", T_TOOL_WRIST)
    doc = {
        "cameras": {
            "overhead": {"driver": "folder", "path": "frames", "intrinsics": "overhead.yaml",
                         "pose": "overhead.pose.yaml", "mount": "fixed"},
            "wrist": {"driver": "opencv", "device": "wrist.avi", "intrinsics": "wrist.yaml",
                      "pose": "wrist.pose.yaml", "mount": "tool", "width_px": W, "height_px": H},
        },
        "robot": {"driver": robot, "host": "192.0.2.10", "speed_m_s": 0.5,
                  "workspace": {"lo_m": [0.0, -0.4, 0.0], "hi_m": [0.9, 0.7, 0.8]}},
        "tool": {"kind": "suction", "cup_radius_m": 0.015},
        "bin": BIN,
        "tray": TRAY,
    }
    if robot == "none":
        del doc["cameras"]["wrist"]
    path = root / "cell.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture
def hardware_files(tmp_path) -> Path:
    return write_hardware_files(tmp_path)
