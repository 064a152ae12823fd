"""The colour → depth pixel map of one RGB-D camera (seed 003 eq (1)) as fitted, and its JSON file.

A :class:`ColorDepthCalibration` holds the map, the camera models it maps between (colour pixels
*undistorted* with ``color_intrinsics``; depth pixels as the depth sensor delivers them), the
correspondences it was fitted on and the residuals (depth pixels). :func:`save_color_depth_calibration`
writes it as JSON (format :data:`FORMAT`) for a recipe to read back with
:func:`load_color_depth_calibration`; :mod:`binpick.calibration.color_depth` measures and fits it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.errors import CalibrationError, ConfigError
from binpick.geometry.camera import CameraIntrinsics, undistort_pixels
from binpick.geometry.color_depth_map import ColorDepthMap

__all__ = ["FORMAT", "ColorDepthCalibration", "load_color_depth_calibration", "save_color_depth_calibration"]

FORMAT = "binpick-color-depth-calibration/1"


@dataclass(frozen=True)
class ColorDepthCalibration:
    """A fitted eq (1) of one camera, what it was fitted on, and how well.

    Attributes:
        camera: the camera's name.
        cmap: the map; its colour pixels are *undistorted* with ``color_intrinsics``.
        color_intrinsics: the colour camera model used to undistort (with its distortion).
        depth_size_px: ``(width, height)`` of the depth image it maps into.
        method: ``"paper"`` or ``"lstsq"`` (:func:`~binpick.geometry.color_depth_map.fit_color_depth_map`).
        residual_rms_px, residual_max_px: distance between the mapped colour corners and the
            measured depth corners, depth pixels.
        uv_color_px, uv_depth_px: ``(N, 2)`` the correspondences (4 corners per measurement).
        side_scales: ``(M, 2)`` the paper's per-measurement ``l_x, l_y`` (side length ratios).
    """

    camera: str
    cmap: ColorDepthMap
    color_intrinsics: CameraIntrinsics
    depth_size_px: tuple[int, int]
    method: str
    residual_rms_px: float
    residual_max_px: float
    uv_color_px: np.ndarray
    uv_depth_px: np.ndarray
    side_scales: np.ndarray

    def depth_pixels(self, uv_color_px: np.ndarray) -> np.ndarray:
        """``(N, 2)`` depth pixels of ``(N, 2)`` pixels of the (distorted) colour image as it is delivered."""
        return self.cmap.apply(undistort_pixels(np.asarray(uv_color_px, float).reshape(-1, 2), self.color_intrinsics))

    def check_frame(self, frame) -> None:
        """Raise CalibrationError when ``frame`` (a :class:`binpick.cell.interface.Frame`) is not of the images
        this calibration was made for."""
        ci = self.color_intrinsics
        rgb_hw = tuple(frame.rgb.shape[:2])
        depth_hw = None if frame.depth_m is None else tuple(frame.depth_m.shape)
        if frame.camera != self.camera or rgb_hw != (ci.height, ci.width) or \
                depth_hw != (self.depth_size_px[1], self.depth_size_px[0]):
            raise CalibrationError(
                f"the colour-depth calibration is of camera {self.camera!r} with {ci.width}x{ci.height} colour and "
                f"{self.depth_size_px[0]}x{self.depth_size_px[1]} depth images, but the frame is of "
                f"{frame.camera!r} with {rgb_hw[::-1]} colour and {None if depth_hw is None else depth_hw[::-1]} "
                f"depth; calibrate the colour-depth map of camera {frame.camera!r} again",
                step="calibrate_color_depth", inputs={"camera": frame.camera})

    def to_dict(self) -> dict:
        m = self.cmap
        return {
            "format": FORMAT, "camera": self.camera, "method": self.method,
            "map": {"l_x": m.l_x, "l_y": m.l_y, "b_x": m.b_x, "b_y": m.b_y},
            "color_pixels": "undistorted with color_intrinsics (binpick.geometry.camera.undistort_pixels)",
            "color_intrinsics": self.color_intrinsics.to_dict(),
            "color_size_px": [self.color_intrinsics.width, self.color_intrinsics.height],
            "depth_size_px": list(self.depth_size_px),
            "residual_depth_px": {"rms": self.residual_rms_px, "max": self.residual_max_px},
            "measurements": len(self.side_scales),
            "side_scales": np.asarray(self.side_scales).tolist(),
            "correspondences": {"color_px": np.asarray(self.uv_color_px).tolist(),
                                "depth_px": np.asarray(self.uv_depth_px).tolist()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> ColorDepthCalibration:
        if d.get("format") != FORMAT:
            raise ValueError(f"format is {d.get('format')!r}, not {FORMAT!r}")
        m, r, c = d["map"], d["residual_depth_px"], d["correspondences"]
        return cls(str(d["camera"]), ColorDepthMap(m["l_x"], m["l_y"], m["b_x"], m["b_y"]),
                   CameraIntrinsics.from_dict(d["color_intrinsics"]),
                   (int(d["depth_size_px"][0]), int(d["depth_size_px"][1])), str(d["method"]),
                   float(r["rms"]), float(r["max"]), np.asarray(c["color_px"], float).reshape(-1, 2),
                   np.asarray(c["depth_px"], float).reshape(-1, 2),
                   np.asarray(d["side_scales"], float).reshape(-1, 2))


def save_color_depth_calibration(path: str | os.PathLike, cal: ColorDepthCalibration) -> Path:
    """Write ``cal`` as JSON, atomically; returns the path."""
    path = Path(path)
    write_json_atomic(path, cal.to_dict())
    return path


def load_color_depth_calibration(path: str | os.PathLike, camera: str = "overhead") -> ColorDepthCalibration:
    """Read a calibration written by :func:`save_color_depth_calibration`.

    Raises:
        CalibrationError: the file is missing or not such a calibration; the message names the
            calibration step that makes it (``camera`` only fills in that step, also as the error's hint).
    """
    import json

    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"no colour-depth calibration at {path}; calibrate the colour-depth map of camera "
                               f"{camera!r} to make it", step="calibrate_color_depth",
                               inputs={"camera": camera, "out": path})
    try:
        return ColorDepthCalibration.from_dict(json.loads(path.read_text()))
    except (ValueError, KeyError, TypeError, IndexError, ConfigError) as e:
        raise CalibrationError(f"{path} is not a colour-depth calibration ({e}); calibrate the colour-depth map of "
                               f"camera {camera!r} again", step="calibrate_color_depth",
                               inputs={"camera": camera, "out": path}) from None
