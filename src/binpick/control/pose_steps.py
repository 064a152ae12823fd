"""Seed 001's controller, the pure steps (chapter 5): the perception callables' types, selection
(Alg 2: the occlusion filter, merging scan views, the highest estimate, the scan views) and
alignment (Alg 5: the aligned camera pose and the error to it, tracking the part between views,
fusing its estimates). :class:`binpick.control.pose_hierarchy.PoseHierarchyController` drives them.

Frames and units: base frame, metres, radians; camera frames OpenCV (x right, y down, z forward).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from binpick.cell.interface import Frame
from binpick.cell.workspace import Box
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import R_align_z, invert_T, make_T, transform_points
from binpick.perception.occlusion_pairs import close_pairs
from binpick.perception.pose_estimate import PoseEstimate

__all__ = [
    "Detect", "Estimate", "Occlusion", "R_LOOK_DOWN", "unoccluded", "select_highest", "merge_views", "scan_views",
    "alignment_pose", "alignment_error", "track_detection", "lying_on", "fuse_estimates", "is_upside_down",
]

Detect = Callable[[Frame], np.ndarray]
"""A frame → ``(N, 4)`` detection boxes ``(x, y, w, h)``, pixels (square: what the pose CNNs were trained on)."""
Estimate = Callable[[Frame, np.ndarray], list["PoseEstimate | None"]]
"""A frame and its ``(N, 4)`` boxes → one pose per box (None where the networks give no usable pose)."""
Occlusion = Callable[[Frame, np.ndarray, np.ndarray], str]
"""A frame, box A, box B → ``"left"`` (A lies on B), ``"right"`` (B lies on A) or ``"same"`` (eq 4.22)."""

R_LOOK_DOWN = np.diag([1.0, -1.0, -1.0])
"""Camera looking straight down, image x along base x (the bin's long side)."""


# ----------------------------------------------------------------------------- selection


def unoccluded(frame: Frame, boxes: np.ndarray, occlusion: Occlusion, factor: float = 1.4) -> np.ndarray:
    """``(N,)`` bool: True for the detections no close neighbour lies on (thesis §4.3, Alg 2).

    Every close pair ``(i, j)``, ``i < j`` (eq 4.21, :func:`close_pairs`) is asked with ``i`` as A
    (left in the pair patch): ``"right"`` (B lies on A) marks ``i`` occluded, ``"left"`` marks ``j``.

    Raises:
        ValueError: the occlusion callable answered something else than left/right/same.
    """
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    keep = np.ones(len(b), dtype=bool)
    for i, j in close_pairs(b, factor):
        label = occlusion(frame, b[i], b[j])
        if label == "right":
            keep[i] = False
        elif label == "left":
            keep[j] = False
        elif label != "same":
            raise ValueError(f"the occlusion classifier answered {label!r}; it must answer left, right or same")
    return keep


def select_highest(estimates: list[PoseEstimate]) -> PoseEstimate | None:
    """The estimate whose origin is highest (base z), None for none (Alg 2: SelectHighest)."""
    return max(estimates, key=lambda e: float(e.p_base_m[2]), default=None)


def merge_views(views: list[tuple[list[PoseEstimate], list[PoseEstimate]]], radius_m: float) -> list[PoseEstimate]:
    """The unoccluded parts of several scan views, each once.

    Args:
        views: per view ``(unoccluded estimates, occluded estimates)``.
        radius_m: estimates closer than this (xy) are the same part; a part occluded in any view is
            dropped (the other view may have missed its neighbour), else its first view's estimate kept.
    """
    occluded = [e.p_base_m[:2] for _, occ in views for e in occ]
    out: list[PoseEstimate] = []
    for kept, _ in views:
        for e in kept:
            taken = occluded + [o.p_base_m[:2] for o in out]
            if not any(np.linalg.norm(e.p_base_m[:2] - q) < radius_m for q in taken):
                out.append(e)
    return out


def scan_views(bin_box: Box, intr: CameraIntrinsics, height_m: float, margin_px: float) -> list[np.ndarray]:
    """``T_base_camera`` of the selection scan: one view over the bin's centre when the bin floor's
    corners all project ``margin_px`` inside its image, else two views over the halves of its longer side.

    Args:
        bin_box: the bin's interior (the workspace's ``bin`` zone); its floor is ``bin_box.lo[2]``.
        intr: the scan camera's intrinsics.
        height_m: camera height above the floor.
        margin_px: how far inside the image the corners must be.

    Returns:
        One or two ``(4, 4)`` camera poses looking straight down (:data:`R_LOOK_DOWN`).
    """
    lo, hi = np.asarray(bin_box.lo, float), np.asarray(bin_box.hi, float)
    floor = lo[2]
    centre = (lo[:2] + hi[:2]) / 2.0

    def view(xy: np.ndarray) -> np.ndarray:
        return make_T(R_LOOK_DOWN, np.r_[xy, floor + height_m])

    corners = np.array([[x, y, floor] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    T = view(centre)
    uv = project_points(transform_points(invert_T(T), corners), intr)
    inside = np.all(np.isfinite(uv)) and uv[:, 0].min() >= margin_px and uv[:, 1].min() >= margin_px and \
        uv[:, 0].max() <= intr.width - 1 - margin_px and uv[:, 1].max() <= intr.height - 1 - margin_px
    if inside:
        return [T]
    axis = int(np.argmax(hi[:2] - lo[:2]))
    quarter = np.zeros(2)
    quarter[axis] = (hi[axis] - lo[axis]) / 4.0
    return [view(centre - quarter), view(centre + quarter)]


# ----------------------------------------------------------------------------- alignment


def alignment_pose(estimate: PoseEstimate, delta_m: float, x_hint: np.ndarray | None = None) -> np.ndarray:
    """Alg 5: ``T_base_camera`` with the optical axis along the reversed estimated normal, the camera at
    ``origin + δ · normal``; the image x axis as close to ``x_hint`` (e.g. the current camera's) as the
    axis allows (base x when None)."""
    n = np.asarray(estimate.normal_base, float)
    n = n / np.linalg.norm(n)
    z = -n
    x = np.array([1.0, 0.0, 0.0]) if x_hint is None else np.asarray(x_hint, float)
    x = x - z * float(x @ z)
    if np.linalg.norm(x) < 1e-6:
        R = R_align_z(z)
    else:
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
    return make_T(R, np.asarray(estimate.p_base_m, float) + delta_m * n)


def alignment_error(T_base_camera: np.ndarray, estimate: PoseEstimate, delta_m: float) -> tuple[float, float]:
    """``(metres, degrees)`` between a camera pose and the one an estimate asks for: the distance from
    the estimated origin to the point ``δ`` ahead on the optical axis, and the angle between the
    optical axis and the reversed estimated normal."""
    c, z = T_base_camera[:3, 3], T_base_camera[:3, 2]
    n = np.asarray(estimate.normal_base, float)
    n = n / np.linalg.norm(n)
    err = float(np.linalg.norm(np.asarray(estimate.p_base_m) - (c + delta_m * z)))
    return err, float(np.degrees(np.arccos(np.clip(-float(n @ z), -1.0, 1.0))))


def track_detection(frame: Frame, estimates: list[PoseEstimate | None], previous: PoseEstimate,
                    box_fraction: float) -> int | None:
    """Index of the estimate whose box centre is nearest ``previous``'s origin projected into ``frame``,
    if nearer than ``box_fraction`` × that box's side (pixels); None when none is (the part is lost)."""
    p_cam = transform_points(invert_T(frame.T_base_camera), np.asarray(previous.p_base_m, float)[None])
    uv = project_points(p_cam, frame.intrinsics)[0]
    best, best_d = None, np.inf
    for i, e in enumerate(estimates):
        if e is None or not np.all(np.isfinite(uv)):
            continue
        x, y, w, h = np.asarray(e.box, float)
        d = float(np.hypot(x + w / 2.0 - uv[0], y + h / 2.0 - uv[1]))
        if d < box_fraction * max(w, h) and d < best_d:
            best, best_d = i, d
    return best


def lying_on(frame: Frame, boxes: np.ndarray, i: int, occlusion: Occlusion, factor: float = 1.4) -> int | None:
    """Index of a close detection (eq 4.21) that the occlusion classifier says lies on detection ``i``,
    None when none does; pairs are asked with the lower index as A, as :func:`unoccluded` asks them."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    for a, c in close_pairs(b, factor):
        if i not in (a, c):
            continue
        label = occlusion(frame, b[a], b[c])
        if (a == i and label == "right") or (c == i and label == "left"):
            return c if a == i else a
    return None


def fuse_estimates(estimates: list[PoseEstimate], T_base_camera: np.ndarray) -> PoseEstimate:
    """The weighted mean of several estimates of one part: origins averaged, normals averaged and
    renormalised (base frame), each weighted by 1 / depth² (a view from twice as far sees the part
    half as large: its errors are about twice as large); box and coefficients from the last,
    camera-frame fields for ``T_base_camera``."""
    if not estimates:
        raise ValueError("fuse_estimates needs at least one estimate")
    last = estimates[-1]
    if len(estimates) == 1:
        return last
    w = np.array([1.0 / max(float(e.p_camera_m[2]), 1e-3) ** 2 for e in estimates])
    p = np.average([e.p_base_m for e in estimates], axis=0, weights=w)
    n = np.sum([wi * np.asarray(e.normal_base) / np.linalg.norm(e.normal_base) for wi, e in zip(w, estimates)],
               axis=0)
    n = n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-9 else np.asarray(last.normal_base, float)
    T_cb = invert_T(T_base_camera)
    return dataclasses.replace(last, p_base_m=p, normal_base=n, p_camera_m=transform_points(T_cb, p[None])[0],
                               normal_camera=T_cb[:3, :3] @ n)


def is_upside_down(estimate: PoseEstimate, max_z: float = 0.0) -> bool:
    """§5.1: the estimated normal points down (base z at or below ``max_z``): the grip face is underneath."""
    n = np.asarray(estimate.normal_base, float)
    return bool(n[2] / np.linalg.norm(n) <= max_z)
