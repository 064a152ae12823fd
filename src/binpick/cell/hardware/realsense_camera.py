"""An Intel RealSense RGB-D camera through ``pyrealsense2`` (the optional extra ``binpick[realsense]``):
colour and depth streams, depth aligned to the colour image, in metres."""

from __future__ import annotations

import threading

import numpy as np

from binpick.cell.hardware.camera_source import Grab
from binpick.cell.hardware.optional_import import import_extra
from binpick.errors import CellError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["RealSenseCamera", "depth_m_from_z16", "intrinsics_from_realsense"]


def depth_m_from_z16(depth_z16: np.ndarray, depth_scale_m: float) -> np.ndarray:
    """``(H, W)`` uint16 depth units → ``(H, W)`` float32 metres, 0 staying 0 (no depth).

    Args:
        depth_z16: the sensor's raw depth image.
        depth_scale_m: metres per unit (``depth_sensor.get_depth_scale()``, 0.001 on most models).
    """
    d = np.asarray(depth_z16)
    if d.ndim != 2 or d.dtype != np.uint16:
        raise ValueError(f"a z16 depth image is (H, W) uint16, got {d.shape} {d.dtype}")
    if not (np.isfinite(depth_scale_m) and depth_scale_m > 0):
        raise ValueError(f"depth scale must be a positive number of metres per unit, got {depth_scale_m!r}")
    return (d.astype(np.float32) * np.float32(depth_scale_m)).astype(np.float32)


def intrinsics_from_realsense(intr: object) -> CameraIntrinsics:
    """A ``pyrealsense2.intrinsics`` (width, height, fx, fy, ppx, ppy, coeffs) as :class:`CameraIntrinsics`.

    The colour stream's Brown–Conrady coefficients are OpenCV's ``(k1, k2, p1, p2, k3)`` in that order.
    """
    coeffs = tuple(float(c) for c in list(getattr(intr, "coeffs", ()) or ())[:5])
    coeffs = coeffs + (0.0,) * (5 - len(coeffs))
    return CameraIntrinsics(int(intr.width), int(intr.height), float(intr.fx), float(intr.fy),  # type: ignore[attr-defined]
                            float(intr.ppx), float(intr.ppy), coeffs)  # type: ignore[attr-defined]


class RealSenseCamera:
    """A RealSense camera (D400 / D500 series), depth aligned to colour.

    Args:
        serial: the camera's serial number (None: the first one found).
        width_px, height_px, fps: the colour and depth stream mode.
        timeout_s: how long a grab waits for a frame set before it fails.
    """

    def __init__(self, serial: str | None = None, width_px: int = 640, height_px: int = 480, fps: int = 30,
                 timeout_s: float = 2.0) -> None:
        rs = import_extra("pyrealsense2", "realsense", "the RealSense camera driver")
        self._rs = rs
        self._timeout_ms = int(timeout_s * 1000)
        self._lock = threading.Lock()
        config = rs.config()
        if serial:
            config.enable_device(str(serial))
        config.enable_stream(rs.stream.color, int(width_px), int(height_px), rs.format.rgb8, int(fps))
        config.enable_stream(rs.stream.depth, int(width_px), int(height_px), rs.format.z16, int(fps))
        self._pipeline = rs.pipeline()
        try:
            profile = self._pipeline.start(config)
        except RuntimeError as e:
            raise CellError(f"RealSense {serial or '(first found)'} did not start: {e}; check the serial number, "
                            "the USB 3 connection and the stream mode") from None
        self._scale_m = float(profile.get_device().first_depth_sensor().get_depth_scale())
        self._align = rs.align(rs.stream.color)
        stream = profile.get_stream(rs.stream.color).as_video_stream_profile()
        self._intrinsics = intrinsics_from_realsense(stream.get_intrinsics())

    @property
    def has_depth(self) -> bool:
        return True

    def own_intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def grab(self) -> Grab:
        with self._lock:
            try:
                frames = self._align.process(self._pipeline.wait_for_frames(self._timeout_ms))
            except RuntimeError as e:
                raise CellError(f"RealSense delivered no frame set within {self._timeout_ms} ms: {e}") from None
            color, depth = frames.get_color_frame(), frames.get_depth_frame()
            if not color or not depth:
                raise CellError("RealSense frame set lacks its colour or depth frame")
            rgb = np.ascontiguousarray(np.asanyarray(color.get_data()))
            depth_m = depth_m_from_z16(np.asanyarray(depth.get_data()), self._scale_m)
        return Grab(rgb, depth_m)

    def close(self) -> None:
        with self._lock:
            self._pipeline.stop()
