"""First level of seed 000: the overhead image → CFN → (m, n) → a point on the bin plane.

The CFN has one output, so it locates one part per image. Where a pick at its
output failed (or nothing was there), binpick paints that spot with the empty-bin
background photo and asks again: the network then answers with another part.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.cell.interface import Frame
from binpick.geometry.camera import pixel_to_plane, project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.perception.networks import Locate, mn_to_pixel

__all__ = ["Suppressed", "OverheadFix", "locate_on_plane", "suppress_regions"]


@dataclass(frozen=True)
class Suppressed:
    """A disc on the bin plane that the locator must not answer again (base frame, metres)."""

    center_base_m: np.ndarray  # (3,)
    radius_m: float


@dataclass(frozen=True)
class OverheadFix:
    point_base_m: np.ndarray  # (3,) on the plane
    mn: tuple[float, float]
    pixel: np.ndarray  # (2,) raw overhead pixel
    stamp_s: float
    source: str = "cfn"  # "cfn"; "cfn+refine" after the fine step; "scan" when the controller looked elsewhere
    cfn_point_base_m: np.ndarray | None = None  # (3,) the CFN's own answer when the fine step moved the fix

    @property
    def cfn_answer_base_m(self) -> np.ndarray:
        """``(3,)`` the CFN's own answer: before the fine step moved the fix, else the fix itself."""
        return self.point_base_m if self.cfn_point_base_m is None else self.cfn_point_base_m


def locate_on_plane(frame: Frame, locate: Locate, plane_z_m: float) -> OverheadFix | None:
    """Run the locator on ``frame`` and intersect the answer's ray with the plane ``z = plane_z_m``.

    Returns None when the ray misses the plane (a broken calibration).
    """
    mn = locate(frame.rgb)
    uv = mn_to_pixel(mn, frame.intrinsics.width, frame.intrinsics.height)
    P = pixel_to_plane(uv, frame.intrinsics, frame.T_base_camera, np.array([0.0, 0.0, plane_z_m]),
                       np.array([0.0, 0.0, 1.0]))
    return None if P is None else OverheadFix(P, mn, uv, frame.stamp_s)


def suppress_regions(frame: Frame, suppressed: Sequence[Suppressed], background: np.ndarray) -> np.ndarray:
    """``frame.rgb`` with each suppressed disc replaced by the same pixels of the empty-bin ``background``."""
    if background.shape != frame.rgb.shape:
        background = cv2.resize(background, (frame.rgb.shape[1], frame.rgb.shape[0]), interpolation=cv2.INTER_AREA)
    mask = np.zeros(frame.rgb.shape[:2], np.uint8)
    T_cam_base = invert_T(frame.T_base_camera)
    for s in suppressed:
        P_cam = transform_points(T_cam_base, np.asarray(s.center_base_m, float)[None])
        uv = project_points(P_cam, frame.intrinsics)[0]
        r_px = s.radius_m * frame.intrinsics.fx / max(float(P_cam[0, 2]), 1e-6)
        cv2.circle(mask, (int(round(uv[0])), int(round(uv[1]))), int(np.ceil(r_px)), 1, thickness=-1)
    out = frame.rgb.copy()
    out[mask > 0] = background[mask > 0]
    return out
