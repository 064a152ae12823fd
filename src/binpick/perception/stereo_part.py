"""Second level of seed 000 (§3.4): one part's 3-D position from its silhouettes in the wrist pair.

Pipeline: segment both images → the left silhouette nearest to the tool axis →
its partner in the right image (nearest to where the left centroid's ray lands at
the expected depth) → both centroids undistorted to ideal pixels → depth by eq (24)
when the calibrated pair is parallel, else by eq (23) → base frame. Optionally a
plane fit to the dense disparity inside the silhouette gives the pick height and
the surface normal: first the silhouette's top face, then the local surface
around the centre's ray (where the cup lands).

The centre stays the silhouette's: SGBM smears the disparity of a textureless
face into its surroundings, and a face rebuilt from the dense points sits
several millimetres off.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.interface import Frame
from binpick.geometry.camera import pixels_to_rays, project_points, undistort_pixels
from binpick.geometry.transforms import invert_T, transform_points
from binpick.perception.blobs import Blob, find_blobs, nearest_blob
from binpick.perception.overhead_locate import Suppressed
from binpick.perception.part_look import LookConfig, PartLook, looks_like_part
from binpick.perception.stereo_equations import is_parallel_pair, point_general, point_parallel
from binpick.geometry.plane_fit import PlaneFit, fit_plane
from binpick.perception.stereo_surface import (disparity, points_left, rectified_mask,
                                               rectify)

__all__ = ["StereoConfig", "StereoEstimate", "locate_in_pair"]


@dataclass(frozen=True)
class StereoConfig:
    threshold: float = 0.5  # segmentation probability cut
    min_area_px: int = 150
    max_area_ratio: float = 2.5  # a right silhouette must be within this factor of the left one's area
    depth_tol_m: float = 0.15  # a pairing whose depth is further than this from the expected one is wrong
    surface: bool = True  # fit a plane to the dense disparity (height + normal)
    top_band_m: float = 0.012  # the top face: points within this of the highest point of the silhouette
    patch_radius_m: float = 0.02  # the local surface under the cup: dense points this close to the centre ray
    max_tilt_deg: float = 45.0  # a steeper fitted plane is distrusted (the normal falls back to the tool axis)
    seed: int = 0


@dataclass(frozen=True)
class StereoEstimate:
    """Where the part under the wrist pair is.

    Attributes:
        point_base_m: ``(3,)`` the silhouette's centre on the part, base frame, metres.
        normal_base: ``(3,)`` unit surface normal (up, base frame); +z when no plane was fitted.
        yaw_base_rad: the silhouette's major axis about base z, or None when round.
        depth_m: the point's depth in the left camera, metres.
        equation: ``"eq24"`` (parallel pair) or ``"eq23"`` (general).
        centroid_left_px, centroid_right_px: ``(2,)`` raw-image centroids used.
        plane: the plane the point lies on (left camera frame): the local surface, else the top face; or None.
        centroid_point_base_m: ``(3,)`` where the two centroid rays meet (eq 24 / 23), before any plane fit;
            a fitted plane far from it comes from a face the dense disparity matched wrongly.
    """

    point_base_m: np.ndarray
    normal_base: np.ndarray
    yaw_base_rad: float | None
    depth_m: float
    equation: str
    centroid_left_px: np.ndarray
    centroid_right_px: np.ndarray
    plane: PlaneFit | None = None
    blobs: tuple[int, int] = field(default=(0, 0))  # silhouettes found left, right
    centroid_point_base_m: np.ndarray | None = None

    @property
    def plane_offset_m(self) -> float:
        """Height of the point on the fitted plane above the centroids' own point (0 without either)."""
        if self.centroid_point_base_m is None:
            return 0.0
        return float(self.point_base_m[2] - self.centroid_point_base_m[2])


def locate_in_pair(left: Frame, right: Frame, prob_left: np.ndarray, prob_right: np.ndarray,
                   axis_point_base_m: np.ndarray, cfg: StereoConfig = StereoConfig(),
                   look: PartLook | None = None, look_cfg: LookConfig = LookConfig(),
                   avoid: Sequence[Suppressed] = ()) -> StereoEstimate | None:
    """The part nearest to ``axis_point_base_m`` (a point on the tool axis at the expected depth).

    Args:
        left, right: the two frames (their intrinsics and poses are the calibration).
        prob_left, prob_right: ``(H, W)`` part probabilities of each image.
        axis_point_base_m: ``(3,)`` base-frame point where the part is expected.
        look: the part's size and colour from its photos; when given, left silhouettes that do not match
            (at the expected depth) are passed over: interferents and stains the segmenter marks.
        look_cfg: the tolerances of that check.
        avoid: discs (base frame) where a pick has just failed: silhouettes whose centre ray meets the
            expected depth inside one are passed over, so the servo moves on to another part.

    Returns:
        The estimate, or None when no matching silhouette pair is found.
    """
    T_left_base = invert_T(left.T_base_camera)
    T_right_left = invert_T(right.T_base_camera) @ left.T_base_camera
    expected_left = transform_points(T_left_base, axis_point_base_m[None])[0]
    blobs_l = find_blobs(prob_left, cfg.threshold, cfg.min_area_px)
    if look is not None:
        m2_per_px2 = (expected_left[2] / left.intrinsics.fx) * (expected_left[2] / left.intrinsics.fy)
        blobs_l = [b for b in blobs_l if looks_like_part(left.rgb[b.mask], b.area_px * m2_per_px2, look, look_cfg)]
    if avoid:
        blobs_l = [b for b in blobs_l
                   if not _in_any(_depth_along_ray(b.centroid_px, left, expected_left[2]), left, avoid)]
    blob_l = nearest_blob(blobs_l, project_points(expected_left[None], left.intrinsics)[0])
    if blob_l is None:
        return None
    depth_guess = _depth_along_ray(blob_l.centroid_px, left, expected_left[2])
    blobs_r = [b for b in find_blobs(prob_right, cfg.threshold, cfg.min_area_px)
               if 1 / cfg.max_area_ratio <= b.area_px / blob_l.area_px <= cfg.max_area_ratio]
    guess_right = project_points(transform_points(T_right_left, depth_guess[None]), right.intrinsics)[0]
    depth_range = (expected_left[2] - cfg.depth_tol_m, expected_left[2] + cfg.depth_tol_m)
    paired = _partner(blob_l, blobs_r, guess_right, left, right, T_right_left, depth_range)
    if paired is None:
        return None
    blob_r, P_left, equation = paired
    P_centroids = P_left
    c_l = blob_l.centroid_px
    plane = None
    if cfg.surface:
        P_dense = _dense_points(left, right, T_right_left, blob_l.mask, expected_left[2])
        top = _top_plane(P_dense, cfg)
        if top is not None:
            P_left = _on_plane(c_l, left, top, fallback=P_left)
            # The surface where the cup lands, not the silhouette's highest face: a hat lying
            # open side up is picked from its inner plate, below the rim.
            plane = _local_patch(P_dense, c_l, left, cfg) or top
            P_left = _on_plane_pair(c_l, blob_r.centroid_px, left, right, T_right_left, plane, P_left)
    R_base_left = left.T_base_camera[:3, :3]
    normal = R_base_left @ plane.normal if plane is not None else np.array([0.0, 0.0, 1.0])
    if normal[2] < np.cos(np.radians(cfg.max_tilt_deg)):
        normal = np.array([0.0, 0.0, 1.0])
    return StereoEstimate(
        point_base_m=transform_points(left.T_base_camera, P_left[None])[0],
        normal_base=normal / np.linalg.norm(normal),
        yaw_base_rad=_yaw_base(blob_l, R_base_left),
        depth_m=float(P_left[2]),
        equation=equation,
        centroid_left_px=c_l,
        centroid_right_px=blob_r.centroid_px,
        plane=plane,
        blobs=(len(blobs_l), len(blobs_r)),
        centroid_point_base_m=transform_points(left.T_base_camera, P_centroids[None])[0],
    )


def _in_any(P_left: np.ndarray, left: Frame, discs: Sequence[Suppressed]) -> bool:
    """Whether the left-camera point ``P_left`` lies (in base xy) inside one of ``discs``."""
    xy = transform_points(left.T_base_camera, P_left[None])[0, :2]
    return any(np.linalg.norm(xy - np.asarray(d.center_base_m)[:2]) < d.radius_m for d in discs)


def _partner(blob_l: Blob, blobs_r: list[Blob], guess_px: np.ndarray, left: Frame, right: Frame,
             T_right_left: np.ndarray, depth_range_m: tuple[float, float] = (0.05, 2.0),
             ) -> tuple[Blob, np.ndarray, str] | None:
    """The right silhouette nearest to where the left one is expected whose pairing gives a depth in
    range (a wrong pairing can put the point behind the cameras, or under the bin), with that left-frame
    point and the equation used."""
    for b in sorted(blobs_r, key=lambda b: float(np.linalg.norm(b.centroid_px - guess_px))):
        try:
            P, equation = _triangulate(blob_l.centroid_px, b.centroid_px, left, right, T_right_left)
        except ValueError:
            continue
        if depth_range_m[0] <= P[2] <= depth_range_m[1]:
            return b, P, equation
    return None


def _depth_along_ray(uv: np.ndarray, frame: Frame, z_m: float) -> np.ndarray:
    """Left-frame point on the pixel's ray at depth ``z_m``."""
    return pixels_to_rays(uv[None], frame.intrinsics)[0] * z_m


def _triangulate(c_l: np.ndarray, c_r: np.ndarray, left: Frame, right: Frame,
                 T_right_left: np.ndarray) -> tuple[np.ndarray, str]:
    """Left-frame point from the two raw centroids: eq (24) for a parallel pair, else eq (23)."""
    il, ir = left.intrinsics, right.intrinsics
    ul = undistort_pixels(c_l[None], il)[0]
    ur = undistort_pixels(c_r[None], ir)[0]
    # Both cameras are put on the left's focal length, as eq (24) assumes identical cameras.
    X_l, Y_l = ul[0] - il.cx, ul[1] - il.cy
    X_r, Y_r = (ur[0] - ir.cx) * il.fx / ir.fx, (ur[1] - ir.cy) * il.fy / ir.fy
    R, t = T_right_left[:3, :3], T_right_left[:3, 3]
    if is_parallel_pair(R, t):
        return point_parallel(X_l, Y_l, X_r, il.fx, -t[0]), "eq24"
    return point_general(X_l, Y_l, X_r, Y_r, il.fx, il.fx, R, t), "eq23"


def _dense_points(left: Frame, right: Frame, T_right_left: np.ndarray, mask_left: np.ndarray,
                  z_expected_m: float) -> np.ndarray:
    """``(N, 3)`` left-frame points of the pair's dense disparity inside the left mask."""
    rect = rectify(left.intrinsics, right.intrinsics, T_right_left)
    disp = disparity(rect, left.rgb, right.rgb, rect.f_px * rect.baseline_m / max(z_expected_m, 0.05))
    return points_left(rect, disp, rectified_mask(rect, mask_left))


def _top_plane(P: np.ndarray, cfg: StereoConfig) -> PlaneFit | None:
    """Plane of the silhouette's top face: the points within ``top_band_m`` of its highest ones."""
    if len(P) < 30:
        return None
    top = P[P[:, 2] < np.percentile(P[:, 2], 5) + cfg.top_band_m]
    return fit_plane(top, np.random.default_rng(cfg.seed))


def _local_patch(P: np.ndarray, uv: np.ndarray, frame: Frame, cfg: StereoConfig) -> PlaneFit | None:
    """Plane of the dense points around the centre's ray (within ``patch_radius_m`` of it)."""
    if len(P) < 30:
        return None
    ray = pixels_to_rays(uv[None], frame.intrinsics)[0]
    ray /= np.linalg.norm(ray)
    off_axis = np.linalg.norm(P - np.outer(P @ ray, ray), axis=1)
    near = P[off_axis < cfg.patch_radius_m]
    if len(near) < 30:
        return None
    # The nearest surface along the ray: drop points far behind the closest layer (a part beneath).
    z = near @ ray
    near = near[z < np.percentile(z, 10) + 0.01]
    return fit_plane(near, np.random.default_rng(cfg.seed), tol_m=0.0015, min_points=20)


def _on_plane(uv: np.ndarray, frame: Frame, plane: PlaneFit, fallback: np.ndarray) -> np.ndarray:
    """Where the pixel's ray meets the fitted plane (left frame); ``fallback`` when it misses."""
    ray = pixels_to_rays(uv[None], frame.intrinsics)[0]
    den = float(plane.normal @ ray)
    if abs(den) < 1e-9:
        return fallback
    t = float(plane.normal @ plane.point) / den
    return ray * t if t > 0 else fallback


def _on_plane_pair(c_l: np.ndarray, c_r: np.ndarray, left: Frame, right: Frame, T_right_left: np.ndarray,
                   plane: PlaneFit, fallback: np.ndarray) -> np.ndarray:
    """The mean of where the left and the right centroid rays meet the plane (left frame).

    Each camera sees the part's side faces on its own side, which pulls its silhouette's centroid off the
    top face that way; the two pulls are opposite, so their mean is the face's centre (a part standing
    60 mm tall was picked 10 mm off its 40 mm face by the left ray alone).
    """
    P_l = _on_plane(c_l, left, plane, fallback)
    T_left_right = invert_T(T_right_left)
    o, d = T_left_right[:3, 3], T_left_right[:3, :3] @ pixels_to_rays(c_r[None], right.intrinsics)[0]
    den = float(plane.normal @ d)
    if abs(den) < 1e-9:
        return P_l
    t = float(plane.normal @ (plane.point - o)) / den
    return (P_l + o + t * d) / 2 if t > 0 else P_l


def _yaw_base(blob: Blob, R_base_left: np.ndarray) -> float | None:
    if not blob.has_orientation:
        return None
    d = R_base_left @ np.array([np.cos(blob.angle_rad), np.sin(blob.angle_rad), 0.0])
    return float(np.arctan2(d[1], d[0]))
