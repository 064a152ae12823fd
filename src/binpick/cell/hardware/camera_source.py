"""What a hardware cell needs of one camera: colour (and depth) images, nothing else.

The camera's model (intrinsics, mount, pose) comes from calibration files (``cell.yaml``), not from the
source; a source that knows its own factory intrinsics (a RealSense) offers them for cameras the file does
not calibrate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from binpick.geometry.camera import CameraIntrinsics

__all__ = ["Grab", "CameraSource"]


@dataclass(frozen=True)
class Grab:
    """One grab of a camera source.

    Attributes:
        rgb: ``(H, W, 3)`` uint8 colour image.
        depth_m: ``(H, W)`` float32 planar depth in metres registered to ``rgb`` (0 where unknown), or None.
    """

    rgb: np.ndarray
    depth_m: np.ndarray | None = None


@runtime_checkable
class CameraSource(Protocol):
    """A camera that delivers images on request."""

    @property
    def has_depth(self) -> bool: ...

    def grab(self) -> Grab:
        """The newest image (and depth); CellError when the camera delivers none."""
        ...

    def own_intrinsics(self) -> CameraIntrinsics | None:
        """The camera's factory intrinsics, or None when it has none to offer."""
        ...

    def close(self) -> None: ...
