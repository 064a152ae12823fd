"""Camera calibration files in OpenCV FileStorage YAML, written atomically.

Keys, as OpenCV's calibration sample writes them: ``image_width``,
``image_height`` (pixels), ``camera_matrix`` (3×3), ``distortion_coefficients``
(5×1, ``k1, k2, p1, p2, k3``) and ``rms`` (pixels); binpick adds ``k1_lsq``,
``k2_lsq`` and ``views_used``. Any OpenCV program can read the file back.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.atomic_io import write_bytes_atomic
from binpick.calibration.camera_calibration import CameraCalibration
from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["CalibrationFile", "save_calibration", "load_calibration", "load_intrinsics"]

_FIX = "calibrate the camera from your checkerboard photos to write it"


@dataclass(frozen=True)
class CalibrationFile:
    """What a calibration YAML holds.

    Attributes:
        intrinsics: K, dist and image size.
        rms_px: RMS reprojection error in pixels (NaN when the file has none).
        k1_lsq, k2_lsq: the paper's least-squares radial terms, None when absent.
    """

    intrinsics: CameraIntrinsics
    rms_px: float
    k1_lsq: float | None = None
    k2_lsq: float | None = None


def calibration_yaml(cal: CameraCalibration) -> str:
    """The FileStorage YAML text of a calibration."""
    intr = cal.intrinsics
    fs = cv2.FileStorage(".yaml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    fs.write("image_width", int(intr.width))
    fs.write("image_height", int(intr.height))
    fs.write("camera_matrix", intr.K)
    fs.write("distortion_coefficients", np.asarray(intr.dist, dtype=np.float64).reshape(5, 1))
    fs.write("rms", float(cal.rms_px))
    fs.write("k1_lsq", float(cal.k1_lsq))
    fs.write("k2_lsq", float(cal.k2_lsq))
    fs.write("views_used", int(cal.views_used))
    return fs.releaseAndGetString()


def save_calibration(path: str | os.PathLike, cal: CameraCalibration) -> Path:
    """Write ``cal`` to ``path`` (``.yaml``/``.yml``) atomically; returns the path."""
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise CalibrationError(f"calibration file {path} must end in .yaml or .yml (OpenCV picks the format from it)")
    write_bytes_atomic(path, calibration_yaml(cal).encode())
    return path


def _real(fs: cv2.FileStorage, key: str) -> float | None:
    node = fs.getNode(key)
    return None if node.empty() or not (node.isReal() or node.isInt()) else float(node.real())


def load_calibration(path: str | os.PathLike) -> CalibrationFile:
    """Read a calibration YAML written by :func:`save_calibration` (or by OpenCV's sample).

    Raises:
        CalibrationError: the file is missing, not FileStorage YAML, or lacks a key.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"no calibration at {path}; {_FIX}", step="calibrate_camera", inputs={"out": path})
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        opened = fs.isOpened()
    except Exception:  # OpenCV raises cv2.error or SystemError on a parse error
        opened = False
    if not opened:
        raise CalibrationError(f"calibration at {path} is not OpenCV FileStorage YAML; {_FIX} again",
                               step="calibrate_camera", inputs={"out": path})
    try:
        K = fs.getNode("camera_matrix").mat()
        dist = fs.getNode("distortion_coefficients").mat()
        width, height = _real(fs, "image_width"), _real(fs, "image_height")
        rms, k1, k2 = _real(fs, "rms"), _real(fs, "k1_lsq"), _real(fs, "k2_lsq")
    finally:
        fs.release()
    missing = [k for k, v in (("camera_matrix", K), ("distortion_coefficients", dist),
                              ("image_width", width), ("image_height", height)) if v is None]
    if missing:
        raise CalibrationError(f"calibration at {path} lacks {', '.join(missing)}; {_FIX} again",
                               step="calibrate_camera", inputs={"out": path})
    try:
        intr = CameraIntrinsics.from_dict({"K": K, "dist": np.asarray(dist).ravel(), "width": width, "height": height})
    except ValueError as e:
        raise CalibrationError(f"calibration at {path} is invalid ({e}); {_FIX} again", step="calibrate_camera",
                               inputs={"out": path}) from None
    return CalibrationFile(intr, float("nan") if rms is None else rms, k1, k2)


def load_intrinsics(path: str | os.PathLike) -> CameraIntrinsics:
    """Only the :class:`CameraIntrinsics` of a calibration YAML (see :func:`load_calibration`)."""
    return load_calibration(path).intrinsics
