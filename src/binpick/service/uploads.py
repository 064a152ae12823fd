"""An uploaded colour (and depth) image and camera file → a :class:`~binpick.cell.interface.Frame`, through
the same readers ``binpick detect`` uses on files (so an upload is checked exactly as a file is)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from binpick.cell.camera_files import read_intrinsics, read_pose
from binpick.cell.description import CellDescription
from binpick.cell.interface import Frame
from binpick.errors import BinpickError, ConfigError
from binpick.perception.frame_files import FilePair, load_frame

__all__ = ["frame_from_upload"]

_COLOR = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
_DEPTH = (".npy", ".png", ".tif", ".tiff")


def _suffix(name: str | None, allowed: tuple[str, ...], default: str) -> str:
    s = Path(name or "").suffix.lower()
    return s if s in allowed else default


def frame_from_upload(rgb: bytes, rgb_name: str | None, depth: bytes | None, depth_name: str | None,
                      depth_scale: float | None, camera_yaml: bytes | None, pose_yaml: bytes | None,
                      description: CellDescription | None, camera: str) -> Frame:
    """The frame of an upload. Without a camera file the cell's model of ``camera`` is used (a fixed camera's
    pose with it); raises ConfigError with one line saying what is wrong with which part."""
    with tempfile.TemporaryDirectory(prefix="binpick-upload-") as tmp:
        root = Path(tmp)
        rgb_path = root / f"rgb{_suffix(rgb_name, _COLOR, '.png')}"
        rgb_path.write_bytes(rgb)
        depth_path = None
        if depth is not None:
            depth_path = root / f"depth{_suffix(depth_name, _DEPTH, '.npy')}"
            depth_path.write_bytes(depth)
        try:
            if camera_yaml is not None:
                (root / "camera.yaml").write_bytes(camera_yaml)
                intr = read_intrinsics(root / "camera.yaml")
            elif description is not None:
                intr = description.camera(camera).intrinsics
            else:
                raise ConfigError("no camera file uploaded and the service has no cell: upload the camera's "
                                  "calibration (OpenCV YAML) as 'camera'")
            if pose_yaml is not None:
                (root / "pose.yaml").write_bytes(pose_yaml)
                T = read_pose(root / "pose.yaml")
            elif description is not None and description.camera(camera).mount == "fixed":
                T = np.asarray(description.camera(camera).T_mount_camera, float)
            else:
                from binpick.recipes.detect_files import T_VIEW

                T = T_VIEW
        except BinpickError as e:
            raise ConfigError(str(e).replace(str(root) + "/", "uploaded ")) from None
        frame, why = load_frame(FilePair(rgb_path, depth_path), intr, T, depth_scale, camera)
        if frame is None:
            raise ConfigError(f"upload: {why}")
        return Frame(frame.camera, frame.rgb, frame.depth_m, frame.intrinsics, frame.T_base_camera, 0.0,
                     {"file": rgb_name or "upload"})
