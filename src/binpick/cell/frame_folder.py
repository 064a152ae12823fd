"""One captured frame as a folder of plain files, written by the service's snapshots and read back by the
folder camera (:mod:`binpick.cell.folder_cell`) and ``binpick replay``.

Files: ``rgb.png`` (lossless colour), ``depth.npy`` (float32 planar depth in metres, 0 where unknown;
absent without depth), ``camera.yaml`` (the colour image's intrinsics, OpenCV FileStorage as the camera
calibration writes), ``depth_camera.yaml`` (a separate depth sensor's intrinsics, only when there is one),
``pose.yaml`` (``T_base_camera`` at capture, metres) and ``frame.json`` (camera name, capture time).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from binpick.atomic_io import write_json_atomic, write_npy_atomic, write_png_atomic
from binpick.cell.camera_files import read_intrinsics, read_pose, write_intrinsics, write_pose
from binpick.cell.interface import Frame
from binpick.errors import ConfigError

__all__ = ["write_frame_folder", "read_frame_folder", "is_frame_folder"]


def write_frame_folder(folder: Path, frame: Frame) -> None:
    """Write ``frame``'s files into ``folder`` (each file atomically)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_png_atomic(folder / "rgb.png", frame.rgb)
    if frame.depth_m is not None:
        write_npy_atomic(folder / "depth.npy", np.asarray(frame.depth_m, np.float32))
    write_intrinsics(folder / "camera.yaml", frame.intrinsics)
    depth_intr = frame.meta.get("depth_intrinsics")
    if depth_intr is not None:
        write_intrinsics(folder / "depth_camera.yaml", depth_intr)  # type: ignore[arg-type]
    write_pose(folder / "pose.yaml", "T_base_camera", frame.T_base_camera)
    write_json_atomic(folder / "frame.json", {"camera": frame.camera, "stamp_s": float(frame.stamp_s)})


def is_frame_folder(folder: Path) -> bool:
    return (Path(folder) / "rgb.png").is_file() and (Path(folder) / "camera.yaml").is_file()


def read_frame_folder(folder: Path) -> Frame:
    """The frame of a folder; ConfigError naming the folder and the file that is wrong."""
    folder = Path(folder)
    try:
        info = json.loads((folder / "frame.json").read_text()) if (folder / "frame.json").is_file() else {}
        bgr = cv2.imread(str(folder / "rgb.png"), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError("rgb.png is missing or not an image")
        depth = None
        if (folder / "depth.npy").is_file():
            depth = np.load(folder / "depth.npy", allow_pickle=False)
            if depth.shape != bgr.shape[:2] and not (folder / "depth_camera.yaml").is_file():
                raise ValueError(f"depth.npy is {depth.shape} but rgb.png {bgr.shape[:2]}")
        meta: dict[str, object] = {"folder": str(folder)}
        if (folder / "depth_camera.yaml").is_file():
            meta["depth_intrinsics"] = read_intrinsics(folder / "depth_camera.yaml")
        T = read_pose(folder / "pose.yaml") if (folder / "pose.yaml").is_file() else np.eye(4)
        return Frame(str(info.get("camera", "overhead")), np.ascontiguousarray(bgr[..., ::-1]),
                     None if depth is None else depth.astype(np.float32), read_intrinsics(folder / "camera.yaml"),
                     T, float(info.get("stamp_s", 0.0)), meta)
    except (OSError, ValueError, KeyError, TypeError, json.JSONDecodeError) as e:
        raise ConfigError(f"frame folder {folder}: {e}; it needs rgb.png and camera.yaml, with depth.npy and "
                          "pose.yaml where known") from None
