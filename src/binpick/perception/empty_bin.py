"""Is the bin empty? A depth image against the empty bin's own depth image (its reference).

Something lies in the bin where the surface is nearer the camera than the empty
bin's by more than ``min_height_m`` over at least ``min_area_m2`` (one connected
patch, after an opening that removes single noisy pixels). The bin is compared:
its inside grown by ``rim_margin_m``, seen at the rim's height, so the floor, the
walls and their tops (a part can come to rest on a wall) are in, and parts in the
tray or the robot outside the bin are not. Pixels without depth (0 or NaN) in either image are ignored.
A stain or a flat sheet thinner than ``min_height_m`` is invisible here: the pick
loop stops on this check only when perception also found nothing.

Frames and units: base frame, metres; the depth is planar (along the optical axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.cell.description import BinRegion
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import invert_T, transform_points

__all__ = ["EmptyBinConfig", "EmptyReference", "bin_mask", "raised_patches", "occupied_patches",
           "compare_with_reference"]


@dataclass(frozen=True)
class EmptyBinConfig:
    """When a depth image differs from the empty bin's (metres, m²).

    Attributes:
        min_height_m: a surface this much nearer the camera than the empty floor is something.
        min_area_m2: ... over a connected patch at least this large (36 mm²: a 6 × 6 mm patch).
        rim_margin_m: the compared region reaches this far beyond the bin's inside (over its walls).
        max_pose_shift_m: a reference taken from a camera pose further than this away is not comparable.
    """

    min_height_m: float = 0.006
    min_area_m2: float = 3.6e-5
    rim_margin_m: float = 0.03
    max_pose_shift_m: float = 0.002

    def __post_init__(self) -> None:
        if not (self.min_height_m > 0 and self.min_area_m2 > 0 and self.rim_margin_m >= 0):
            raise ConfigError(f"empty-bin check: min_height_m and min_area_m2 must be > 0, rim_margin_m >= 0; "
                              f"got {self}")


@dataclass(frozen=True, eq=False)
class EmptyReference:
    """One camera's view of the empty bin.

    Attributes:
        camera: the camera's name.
        depth_m: ``(H, W)`` float32 planar depth of the empty bin (0: unknown), pixels of ``intrinsics``.
        intrinsics: of the depth image's pixels.
        T_base_camera: ``(4, 4)`` the camera's pose when it was taken.
        rgb: ``(H', W', 3)`` uint8 colour image, if kept (not compared: the light changes).
    """

    camera: str
    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    T_base_camera: np.ndarray
    rgb: np.ndarray | None = None


def bin_mask(intr: CameraIntrinsics, T_base_camera: np.ndarray, region: BinRegion, margin_m: float,
             z_m: float | None = None, samples_per_edge: int = 16) -> np.ndarray:
    """``(H, W)`` bool: the pixels inside the bin's outline grown by ``margin_m`` (shrunk if negative), the
    outline taken at height ``z_m`` (None: the floor's), lens distortion included."""
    lo, hi = region.lo_xy_m - margin_m, region.hi_xy_m + margin_m
    if np.any(hi <= lo):
        return np.zeros((intr.height, intr.width), bool)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    t = np.linspace(0.0, 1.0, samples_per_edge, endpoint=False)[:, None]
    outline = np.vstack([a + t * (b - a) for a, b in zip(corners, np.roll(corners, -1, axis=0))])
    P = np.c_[outline, np.full(len(outline), region.floor_z_m if z_m is None else z_m)]
    P_cam = transform_points(invert_T(T_base_camera), P)
    mask = np.zeros((intr.height, intr.width), np.uint8)
    if np.any(P_cam[:, 2] <= 1e-6):
        return mask.astype(bool)
    uv = project_points(P_cam, intr)
    cv2.fillPoly(mask, [np.round(uv).astype(np.int32)], 1)
    return mask.astype(bool)


def raised_patches(depth_m: np.ndarray, reference_m: np.ndarray, mask: np.ndarray, min_height_m: float,
                   fx_fy: float, min_area_m2: float = 0.0) -> list[tuple[np.ndarray, float]]:
    """``(pixel mask, area m²)`` of the connected patches inside ``mask`` where ``depth_m`` is nearer the
    camera than ``reference_m`` (the empty bin) by more than ``min_height_m`` (all ``(H, W)``, metres; 0 or
    NaN unknown), largest first, each at least ``min_area_m2`` as seen (a pixel at depth z covers
    z² / (fx·fy); ``fx_fy`` = fx·fy in px²)."""
    d = np.nan_to_num(np.asarray(depth_m, np.float64), nan=0.0)
    r = np.nan_to_num(np.asarray(reference_m, np.float64), nan=0.0)
    if d.shape != r.shape or d.shape != mask.shape:
        raise ConfigError(f"the depth image {d.shape} and the empty-bin reference {r.shape} differ in size: "
                          "capture the reference again with the same camera settings")
    near = mask & (d > 0) & (r > 0) & (r - d > min_height_m)
    near = cv2.morphologyEx(near.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, _, _ = cv2.connectedComponentsWithStats(near, connectivity=8)
    areas = np.bincount(labels.ravel(), weights=(d * d).ravel() / fx_fy, minlength=n)
    order = sorted(range(1, n), key=lambda k: -areas[k])
    return [(labels == k, float(areas[k])) for k in order if areas[k] >= min_area_m2]


def occupied_patches(depth_m: np.ndarray, reference_m: np.ndarray, mask: np.ndarray, intr: CameraIntrinsics,
                     cfg: EmptyBinConfig) -> list[float]:
    """Areas (m², largest first) of the connected patches inside ``mask`` where ``depth_m`` is nearer than
    ``reference_m`` by more than ``cfg.min_height_m`` (all ``(H, W)``, metres)."""
    return [a for _m, a in raised_patches(depth_m, reference_m, mask, cfg.min_height_m, intr.fx * intr.fy)]


def compare_with_reference(depth_m: np.ndarray, T_base_camera: np.ndarray, reference: EmptyReference,
                           region: BinRegion, cfg: EmptyBinConfig = EmptyBinConfig()) -> tuple[bool | None, str]:
    """``(empty, why)``: whether the bin's floor in ``depth_m`` matches the empty reference; None when the
    two were taken from different camera poses (not comparable)."""
    shift = float(np.linalg.norm(np.asarray(T_base_camera)[:3, 3] - reference.T_base_camera[:3, 3]))
    if shift > cfg.max_pose_shift_m:
        return None, f"{reference.camera}: the reference was taken {shift * 1000:.0f} mm away from this view"
    mask = bin_mask(reference.intrinsics, reference.T_base_camera, region, cfg.rim_margin_m, region.rim_z_m)
    areas = occupied_patches(depth_m, reference.depth_m, mask, reference.intrinsics, cfg)
    big = [a for a in areas if a >= cfg.min_area_m2]
    if big:
        return False, (f"{reference.camera}: {len(big)} patch(es) above the empty bin, the largest "
                       f"{big[0] * 1e4:.1f} cm²")
    return True, f"{reference.camera}: the bin matches its empty reference (nothing over {cfg.min_height_m * 1000:.0f} mm)"
