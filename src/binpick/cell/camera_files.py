"""A camera's model on disk: its intrinsics file and its pose file.

* Intrinsics: the OpenCV FileStorage YAML that ``binpick calibrate camera`` (and OpenCV's own calibration
  sample) writes: ``camera_matrix`` (3×3, pixels), ``distortion_coefficients`` (4, 5 or more; OpenCV order
  ``k1, k2, p1, p2, k3``), ``image_width``, ``image_height``.
* Pose: a 4×4 rigid transform in metres, either FileStorage YAML under one of :data:`POSE_KEYS`
  (what ``binpick calibrate handeye`` writes) or plain text, four rows of four numbers (what many robot
  tools and datasets write, e.g. ``cam0.T_world_camera.txt``).

Every reader raises :class:`~binpick.errors.CalibrationError` with one line naming the file, what is wrong
and how to make it.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from binpick.atomic_io import write_bytes_atomic
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["POSE_KEYS", "read_intrinsics", "intrinsics_yaml", "write_intrinsics", "read_pose", "write_pose"]

POSE_KEYS = ("T_base_camera", "T_tool_camera", "T_world_camera", "T")
_MAKE_INTR = "write it with the camera calibration (OpenCV FileStorage YAML: camera_matrix, distortion_coefficients, image_width, image_height)"
_MAKE_POSE = "write it with the hand-eye calibration, or as 4 rows of 4 numbers (metres)"


def _step(what: str):
    """The workflow step that writes a ``what`` file (the camera calibration), or None."""
    return "calibrate_camera" if what == "camera" else None


def _open(path: Path, what: str, fix: str) -> cv2.FileStorage:
    if not path.is_file():
        raise CalibrationError(f"{what} file {path} does not exist; {fix}", step=_step(what))
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_YAML)
    except (cv2.error, SystemError):  # OpenCV's parser raises SystemError on malformed YAML
        fs = None
    if fs is None or not fs.isOpened():
        raise CalibrationError(f"{what} file {path} is not OpenCV FileStorage YAML; {fix}", step=_step(what))
    return fs


def read_intrinsics(path: str | os.PathLike) -> CameraIntrinsics:
    """The :class:`CameraIntrinsics` of an OpenCV calibration YAML (see the module docstring).

    Distortion with more than five coefficients (the rational model) is accepted only when the extra ones
    are zero; fewer than five are padded with zeros.
    """
    path = Path(path)
    fs = _open(path, "camera", _MAKE_INTR)
    try:
        K = fs.getNode("camera_matrix").mat()
        dist_node = fs.getNode("distortion_coefficients")
        dist = np.zeros(5) if dist_node.empty() else np.ravel(dist_node.mat()).astype(float)
        w, h = fs.getNode("image_width"), fs.getNode("image_height")
        size = (int(w.real()), int(h.real())) if not (w.empty() or h.empty()) else None
    except (cv2.error, SystemError, ValueError, TypeError, OverflowError) as e:
        raise CalibrationError(f"camera file {path} is malformed ({str(e).strip().splitlines()[-1][:120]}); "
                               f"{_MAKE_INTR}", step="calibrate_camera") from None
    finally:
        fs.release()
    if K is None or np.shape(K) != (3, 3):
        raise CalibrationError(f"camera file {path} has no 3x3 camera_matrix; {_MAKE_INTR}", step="calibrate_camera")
    if size is None:
        raise CalibrationError(f"camera file {path} lacks image_width/image_height; add them (pixels) or {_MAKE_INTR}", step="calibrate_camera")
    if dist.size > 5 and np.any(np.abs(dist[5:]) > 0):
        raise CalibrationError(f"camera file {path} has {dist.size} distortion coefficients; binpick models k1, k2, "
                               "p1, p2, k3 only: recalibrate without the rational/thin-prism model")
    d5 = np.zeros(5)
    d5[: min(5, dist.size)] = dist[:5]
    K = np.asarray(K, float)
    try:
        return CameraIntrinsics(size[0], size[1], K[0, 0], K[1, 1], K[0, 2], K[1, 2], tuple(float(v) for v in d5))
    except ValueError as e:
        raise CalibrationError(f"camera file {path}: {e}; {_MAKE_INTR}", step="calibrate_camera") from None


def intrinsics_yaml(intr: CameraIntrinsics, extra: dict[str, float] | None = None) -> str:
    """FileStorage YAML text of ``intr`` (the keys :func:`read_intrinsics` reads), plus ``extra`` numbers."""
    fs = cv2.FileStorage(".yaml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("image_width", int(intr.width))
    fs.write("image_height", int(intr.height))
    fs.write("camera_matrix", np.asarray(intr.K, float))
    fs.write("distortion_coefficients", np.asarray(intr.dist, dtype=np.float64).reshape(5, 1))
    for k, v in (extra or {}).items():
        fs.write(k, float(v))
    return fs.releaseAndGetString()


def write_intrinsics(path: str | os.PathLike, intr: CameraIntrinsics, extra: dict[str, float] | None = None) -> Path:
    """Write ``intr`` as OpenCV FileStorage YAML, atomically; returns the path."""
    path = Path(path)
    write_bytes_atomic(path, intrinsics_yaml(intr, extra).encode())
    return path


def _check_rigid(T: np.ndarray, path: Path) -> np.ndarray:
    T = np.asarray(T, float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise CalibrationError(f"pose file {path} must hold a finite 4x4 matrix, got shape {T.shape}; {_MAKE_POSE}")
    R = T[:3, :3]
    if (not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6) or not np.allclose(R @ R.T, np.eye(3), atol=1e-4)
            or np.linalg.det(R) < 0):
        raise CalibrationError(f"pose file {path} is not a rigid transform (rotation not orthonormal or last row "
                               f"not 0 0 0 1); {_MAKE_POSE}")
    if np.abs(T[:3, 3]).max() > 100:
        raise CalibrationError(f"pose file {path} has a translation of {np.abs(T[:3, 3]).max():.0f}: poses are in "
                               "metres (divide millimetres by 1000)")
    return T


def read_pose(path: str | os.PathLike, key: str | None = None) -> np.ndarray:
    """``(4, 4)`` a rigid pose in metres from FileStorage YAML (``key``, else the first of :data:`POSE_KEYS`
    present) or a plain-text 4×4 file."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"pose file {path} does not exist; {_MAKE_POSE}")
    text = path.read_text(errors="replace")
    if text.lstrip().startswith("%YAML") or ":" in text:
        fs = _open(path, "pose", _MAKE_POSE)
        try:
            for k in ([key] if key else list(POSE_KEYS)):
                node = fs.getNode(k)
                if not node.empty():
                    return _check_rigid(node.mat(), path)
        except (cv2.error, SystemError, ValueError, TypeError) as e:
            raise CalibrationError(f"pose file {path} is malformed ({str(e).strip().splitlines()[-1][:120]}); "
                                   f"{_MAKE_POSE}") from None
        finally:
            fs.release()
        raise CalibrationError(f"pose file {path} has none of the keys {', '.join([key] if key else POSE_KEYS)}; "
                               f"{_MAKE_POSE}")
    try:
        T = np.loadtxt(path, dtype=float, ndmin=2)
    except ValueError as e:
        raise CalibrationError(f"pose file {path} is neither FileStorage YAML nor 4x4 numbers ({e}); "
                               f"{_MAKE_POSE}") from None
    return _check_rigid(T, path)


def write_pose(path: str | os.PathLike, key: str, T: np.ndarray) -> Path:
    """Write ``T`` (4×4, metres) under ``key`` as FileStorage YAML, atomically; returns the path."""
    path = Path(path)
    fs = cv2.FileStorage(".yaml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write(key, np.asarray(T, float))
    write_bytes_atomic(path, fs.releaseAndGetString().encode())
    return path
