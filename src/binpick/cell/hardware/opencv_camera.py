"""A camera read through OpenCV's ``VideoCapture``: a USB or built-in camera by index, a stream URL
(RTSP, HTTP) or a video file, which replays as a camera and starts again at its end."""

from __future__ import annotations

import threading

import cv2
import numpy as np

from binpick.cell.hardware.camera_source import Grab
from binpick.errors import CellError, ConfigError

__all__ = ["OpenCVCamera"]


class OpenCVCamera:
    """A colour camera through ``cv2.VideoCapture`` (no depth).

    Args:
        device: a camera index (``0``), a stream URL or a video file path.
        width_px, height_px: the capture size to ask for (None: the camera's default); a camera that
            delivers another size is an error at the first grab, since its calibration would not fit.
        flush: frames dropped before each grab, so that a live camera's buffered, older frames are not
            returned (0 for files and streams that should be read frame by frame).
        retries: how often a failed read reopens the device before the grab fails.
    """

    def __init__(self, device: int | str, width_px: int | None = None, height_px: int | None = None,
                 flush: int | None = None, retries: int = 1) -> None:
        self._device = device
        self._size = (width_px, height_px)
        self._flush = (2 if isinstance(device, int) else 0) if flush is None else max(0, int(flush))
        self._retries = max(0, int(retries))
        self._lock = threading.Lock()
        self._cap = self._open()

    def _open(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(self._device)
        if not cap.isOpened():
            raise ConfigError(f"OpenCV cannot open camera {self._device!r}; check the index, URL or file, and "
                              "that no other program holds the camera")
        w, h = self._size
        if w:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, int(w))
        if h:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, int(h))
        if isinstance(self._device, int):
            cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        return cap

    @property
    def has_depth(self) -> bool:
        return False

    def own_intrinsics(self):
        return None

    def _read(self) -> np.ndarray | None:
        for _ in range(self._flush):
            self._cap.grab()
        ok, bgr = self._cap.read()
        if not ok and self._cap.get(cv2.CAP_PROP_FRAME_COUNT) > 0:  # a file at its end: from the start
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, bgr = self._cap.read()
        return bgr if ok and bgr is not None and bgr.size else None

    def grab(self) -> Grab:
        with self._lock:
            bgr = self._read()
            for _ in range(self._retries if bgr is None else 0):
                self._cap.release()
                self._cap = self._open()
                bgr = self._read()
                if bgr is not None:
                    break
            if bgr is None:
                raise CellError(f"camera {self._device!r} delivered no frame (after {self._retries} reopen(s))")
        if bgr.ndim == 2:
            bgr = cv2.cvtColor(bgr, cv2.COLOR_GRAY2BGR)
        w, h = self._size
        if (w and bgr.shape[1] != w) or (h and bgr.shape[0] != h):
            raise CellError(f"camera {self._device!r} delivers {bgr.shape[1]}x{bgr.shape[0]} images, not the "
                            f"{w}x{h} asked for; set the size it supports")
        return Grab(np.ascontiguousarray(bgr[..., ::-1]))

    def close(self) -> None:
        with self._lock:
            self._cap.release()
