"""Seed 002 §5–7: class map → instances → 3D pick points in the robot base frame, in pick order."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.errors import ConfigError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.depth import normal_image, point_at, smooth_xyz, surface_normal, xyz_image
from binpick.geometry.transforms import transform_points
from binpick.perception.bin_roi import Roi, crop_padded
from binpick.perception.watershed_instances import (
    Instance,
    WatershedConfig,
    interior_point,
    split_instances,
)

__all__ = ["CropGeometry", "PickPointConfig", "PickTarget", "pick_targets", "region_pick_point"]

_RULES = ("centre", "face")


@dataclass(frozen=True)
class PickPointConfig:
    """Where on an instance to pick.

    Attributes:
        rule: ``"centre"``: the instance's most interior pixel (the paper: its centre).
            ``"face"``: the most interior pixel of the instance's largest flat face, the
            faces being split where the depth's normals bend by more than ``crease_deg``.
            A prism lying on its side shows three faces from above; its centre lies on
            the top one, but a few millimetres off its mid-line already breaks the seal
            of a cup as wide as that face.
        crease_deg: normal change between pixels ``2 · normal_step_px`` apart that separates faces.
        normal_step_px: pixel step of the normal estimate.
        smooth_px: σ (pixels) of the Gaussian smoothing of the points the normals come from
            (a depth camera's noise of a millimetre would otherwise turn every pixel into a crease).
        normal_radius_px: half-size of the window (pixels of the face only) whose points give the normal.
        max_tilt_deg: faces steeper than this are not picked from (unless nothing else is left).
    """

    rule: str = "face"
    crease_deg: float = 20.0
    normal_step_px: int = 3
    smooth_px: float = 2.0
    normal_radius_px: int = 10
    max_tilt_deg: float = 50.0

    def __post_init__(self) -> None:
        if self.rule not in _RULES:
            raise UnknownNameError("pick-point rule", self.rule, _RULES)
        if not 0 < self.crease_deg < 90 or self.normal_step_px < 1 or self.normal_radius_px < 1:
            raise ConfigError("need 0 < crease_deg < 90, normal_step_px >= 1 and normal_radius_px >= 1")


@dataclass(frozen=True)
class PickTarget:
    """One instance to pick. ``centre_px``: full-image pixel (u, v) of the pick point; ``point_base_m``:
    (3,) base frame; ``normal_base``: (3,) unit surface normal there (base frame, upwards), or None."""

    instance: Instance
    class_id: int
    centre_px: tuple[float, float]
    point_base_m: np.ndarray
    normal_base: np.ndarray | None = None


def pick_targets(class_map: np.ndarray, depth_m: np.ndarray, intr: CameraIntrinsics, T_base_camera: np.ndarray,
                 roi: Roi, n_object_classes: int, cfg: WatershedConfig, points: PickPointConfig | None = None
                 ) -> tuple[np.ndarray, list[PickTarget]]:
    """Instances of the crop's class map and their pick points, highest first.

    Args:
        class_map: ``(roi.h, roi.w)`` class ids of the bin crop (0 background, 1..K surfaces,
            K+1..2K borders).
        depth_m: ``(H, W)`` planar depth of the full overhead image (0 = unknown).
        intr, T_base_camera: the overhead camera's calibration and pose (eq 4: ``T_rp = T_rc · T_cp``).
        roi: where the crop lies in the full image.
        points: where on each instance to pick (default :class:`PickPointConfig`).

    Returns:
        The crop's instance label map and the targets. Pick order: highest point first,
        the part most likely on top of the pile, whose pick disturbs no other part.
        Instances without depth around their pick pixel are left out.
    """
    points = points or PickPointConfig()
    surfaces = list(range(1, n_object_classes + 1))
    borders = list(range(n_object_classes + 1, 2 * n_object_classes + 1))
    labels, instances = split_instances(class_map, surfaces, borders, cfg)
    scene = CropGeometry.of(depth_m, intr, T_base_camera, roi, points)
    targets = []
    for inst in instances:
        pick = region_pick_point(labels == inst.label, scene, points)
        if pick is not None:
            uv, p_base, n_base = pick
            targets.append(PickTarget(inst, inst.class_id, uv, p_base, n_base))
    targets.sort(key=lambda t: -float(t.point_base_m[2]))
    return labels, targets


@dataclass(frozen=True, eq=False)
class CropGeometry:
    """The bin crop's 3D points and normals (camera frame, NaN where unknown) and the camera pose."""

    xyz: np.ndarray  # (h, w, 3) metres
    normals: np.ndarray  # (h, w, 3) unit, towards the camera
    roi: Roi
    T_base_camera: np.ndarray

    @classmethod
    def of(cls, depth_m: np.ndarray, intr: CameraIntrinsics, T_base_camera: np.ndarray, roi: Roi,
           points: PickPointConfig) -> CropGeometry:
        xyz = crop_padded(xyz_image(depth_m, intr), roi)
        xyz[~np.isfinite(xyz).all(axis=2) | (xyz[..., 2] <= 0)] = np.nan  # padding and holes
        normals = normal_image(smooth_xyz(xyz, points.smooth_px), points.normal_step_px)
        return cls(xyz, normals, roi, np.asarray(T_base_camera, float))

    @property
    def up_cam(self) -> np.ndarray:
        """The base frame's +z in the camera frame."""
        return self.T_base_camera[:3, :3].T @ np.array([0.0, 0.0, 1.0])


def region_pick_point(own: np.ndarray, scene: CropGeometry, points: PickPointConfig
                      ) -> tuple[tuple[float, float], np.ndarray, np.ndarray | None] | None:
    """Pick pixel (full image), point (base frame, m) and normal (base frame, up) of one instance's
    crop mask ``own`` by ``points.rule``; None without depth there."""
    face = _best_face(own, scene.normals, scene.up_cam, points) if points.rule == "face" else None
    region = own if face is None else face
    uv = _suction_pixel(region)
    p_cam = point_at(scene.xyz, uv)
    if p_cam is None:
        return None
    n_cam = surface_normal(_window(scene.xyz, region, uv, points.normal_radius_px), towards=scene.up_cam)
    R = scene.T_base_camera[:3, :3]
    full = scene.roi.to_full(np.asarray(uv))
    return ((float(full[0]), float(full[1])), transform_points(scene.T_base_camera, p_cam[None])[0],
            None if n_cam is None else R @ n_cam)


def _best_face(own: np.ndarray, normals: np.ndarray, up_cam: np.ndarray, cfg: PickPointConfig) -> np.ndarray | None:
    """The instance's flat face with the largest inscribed circle, among those tilted at most
    ``cfg.max_tilt_deg`` (any face if none is); None when no pixel has a normal."""
    v, u = np.nonzero(own)
    v0, v1, u0, u1 = v.min(), v.max() + 1, u.min(), u.max() + 1
    n = normals[v0:v1, u0:u1]
    ok = own[v0:v1, u0:u1] & np.isfinite(n).all(axis=2)
    s, cos_crease = cfg.normal_step_px, np.cos(np.radians(cfg.crease_deg))
    crease = np.zeros(ok.shape, bool)
    for axis in (0, 1):  # compare each normal with the one 2·s pixels further along v and along u
        a = np.moveaxis(n, axis, 0)
        bent = np.einsum("...k,...k->...", a[:-2 * s], a[2 * s:]) < cos_crease
        c = np.moveaxis(crease, axis, 0)
        c[:-2 * s] |= bent
        c[2 * s:] |= bent
    faces = ok & ~crease
    # a small hole in the depth (sensor speckle, a dropout) lies on the face around it: without it, each hole
    # would cut the face and move its inscribed circle; large holes (a steep side, a shadow) stay out
    holes = own[v0:v1, u0:u1] & ~ok
    if holes.any():
        _, hl, stats, _ = cv2.connectedComponentsWithStats(holes.astype(np.uint8), connectivity=8)
        faces |= holes & (stats[hl, cv2.CC_STAT_AREA] <= 4 * (2 * s + 1) ** 2) & ~crease
    count, cc = cv2.connectedComponents(faces.astype(np.uint8), connectivity=4)
    if count <= 1:
        return None
    best, best_key = None, None
    cos_tilt = np.cos(np.radians(cfg.max_tilt_deg))
    for k in range(1, count):
        comp = cc == k
        if not (comp & ok).any():  # filled holes alone, no measured face
            continue
        radius = float(cv2.distanceTransform(np.pad(comp, 1).astype(np.uint8), cv2.DIST_L2, 3).max())
        mean_n = np.nanmean(n[comp & ok], axis=0)
        upright = float(mean_n @ up_cam) / max(float(np.linalg.norm(mean_n)), 1e-9) >= cos_tilt
        key = (upright, radius)
        if best_key is None or key > best_key:
            best, best_key = comp, key
    if best is None:
        return None
    out = np.zeros(own.shape, bool)
    out[v0:v1, u0:u1] = best
    return out


def _suction_pixel(region: np.ndarray, clearance: float = 0.7) -> tuple[float, float]:
    """The region's centroid where the cup has room there (distance to the outline at least ``clearance``
    of the largest), else its most interior pixel. Along a rectangle's mid-line every pixel is equally
    interior, so the most interior pixel would slide with any speck of noise on the outline; the
    centroid does not."""
    v, u = np.nonzero(region)
    cu, cv_ = float(u.mean()), float(v.mean())
    dist = cv2.distanceTransform(np.pad(region, 1).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    if dist[round(cv_), round(cu)] >= clearance * float(dist.max()):
        return cu, cv_
    return interior_point(region)


def _window(xyz: np.ndarray, region: np.ndarray, uv: tuple[float, float], r: int) -> np.ndarray:
    """The points of ``region`` (crop mask) within ``r`` px of ``uv`` (crop pixel)."""
    u, v = (round(c) for c in uv)
    v0, v1, u0, u1 = max(v - r, 0), min(v + r + 1, region.shape[0]), max(u - r, 0), min(u + r + 1, region.shape[1])
    return xyz[v0:v1, u0:u1][region[v0:v1, u0:u1]]
