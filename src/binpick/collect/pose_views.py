"""Where a wrist camera looks from, and whether a view of a part is usable (seed 001 §6.1).

Pure geometry (:func:`view_rotation`, :func:`camera_pose_for_pixel`, boxes) and
the two staged steps every wrist-camera capture takes: put the camera at a pose
(:func:`pose_camera`: the arm teleported by the stager) and check what it sees
of the part (:func:`check_view`: from the label source's instance renders).

Frames and units: base frame, metres; camera frames OpenCV (x right, y down,
z forward); pixel boxes ``(x, y, w, h)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Cell
from binpick.collect.labels import LabelSource
from binpick.collect.stager import Stager
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays, project_points
from binpick.geometry.transforms import R_align_z, invert_T, make_T, transform_points
from binpick.perception.pose_estimate import square_box

__all__ = ["PartView", "camera_pose_for_pixel", "check_view", "hog_box", "jitter_box", "mask_box", "pose_camera",
           "tool_camera", "view_rotation"]


def mask_box(mask: np.ndarray) -> np.ndarray | None:
    """``(4,)`` ``(x, y, w, h)`` pixel bounding box of a boolean ``(H, W)`` mask, None when empty."""
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return None
    return np.array([cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1], float)


def jitter_box(box: np.ndarray, rng: np.random.Generator, scale: float, shift: float) -> np.ndarray:
    """A square box with its side times ``exp(U(-ln(1+scale), ln(1+scale)))`` and its centre moved by
    ``U(-shift, shift)`` of the side in x and y (pixels; ``box`` square)."""
    x, y, w, h = np.asarray(box, np.float64)
    s = w * float(np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale)))) if scale > 0 else w
    c = np.array([x + w / 2.0, y + h / 2.0]) + rng.uniform(-shift, shift, 2) * s
    return np.array([c[0] - s / 2.0, c[1] - s / 2.0, s, s])


def view_rotation(normal_base: np.ndarray, tilt_rad: float, azimuth_rad: float, roll_rad: float) -> np.ndarray:
    """``(3, 3)`` camera orientation (OpenCV axes, base frame) whose optical axis makes ``tilt_rad``
    with ``-normal_base`` (the direction looking down onto the part), turned about ``-normal`` by
    ``azimuth_rad``, and rolled about the optical axis by ``roll_rad``."""
    R_n = R_align_z(-np.asarray(normal_base, np.float64))
    z = R_n @ np.array([np.sin(tilt_rad) * np.cos(azimuth_rad), np.sin(tilt_rad) * np.sin(azimuth_rad),
                        np.cos(tilt_rad)])
    return R_align_z(z, roll_rad)


def camera_pose_for_pixel(R_base_camera: np.ndarray, point_base: np.ndarray, uv_px: np.ndarray,
                          depth_m: float, intr: CameraIntrinsics) -> np.ndarray:
    """``(4, 4)`` camera pose with orientation ``R_base_camera`` that sees ``point_base`` at pixel ``uv_px``
    (distorted image) at depth ``depth_m`` (its camera z)."""
    ray = pixels_to_rays(np.asarray(uv_px, np.float64).reshape(1, 2), intr)[0]
    return make_T(R_base_camera, np.asarray(point_base, np.float64) - R_base_camera @ (ray * depth_m))


def tool_camera(cell: Cell, camera: str) -> tuple[CameraIntrinsics, np.ndarray]:
    """The intrinsics and ``(4, 4)`` ``T_tool_camera`` of a camera on the tool; ConfigError for a fixed one."""
    model = cell.describe().camera(camera)
    if model.mount != "tool":
        raise ConfigError(f"camera {camera!r} is fixed, but these captures move it with the tool: give the cell a "
                          f"wrist camera named {camera!r}")
    return model.intrinsics, np.asarray(model.T_mount_camera, np.float64)


def pose_camera(stager: Stager, T_base_camera: np.ndarray, T_tool_camera: np.ndarray) -> bool:
    """Teleport the arm so the wrist camera is at ``T_base_camera``; False (nothing changed) when unreachable."""
    return stager.pose_tool(T_base_camera @ invert_T(T_tool_camera))


@dataclass(frozen=True)
class PartView:
    """A usable view of the target part: its true mask's ``(x, y, w, h)`` box and visible pixel count."""

    mask_box: np.ndarray
    visible_px: int


def check_view(cell: Cell, stager: Stager, labels: LabelSource, camera: str, part_id: int, vertices: np.ndarray,
               T_part: np.ndarray, T_tool_camera: np.ndarray, min_visible: float, margin: int) -> PartView | None:
    """The part's view if it is wholly in ``camera``'s view, ``margin`` px away from the border, not hidden
    by the tool (instance render with and without the robot) or by other parts, and not cut by a wall
    (its mask box ≈ the box of its projected mesh ``vertices``, ``(N, 3)`` part frame); else None."""
    if len(stager.part_ids()) > 1:  # neighbours may hide part of it too: the visibility renders it alone
        v = labels.visibility(camera).get(part_id)
        if v is None or v.unoccluded_px < 100 or v.visible_fraction < min_visible:
            return None
        full = labels.instances(camera) == part_id
    else:
        full = labels.instances(camera) == part_id
        n_alone = int((labels.instances(camera, hide_robot=True) == part_id).sum())
        if n_alone < 100 or full.sum() < min_visible * n_alone:
            return None
    box = mask_box(full)
    H, W = full.shape
    x, y, w, h = box
    if x < margin or y < margin or x + w > W - margin or y + h > H - margin:
        return None
    T_cam = cell.tool_pose() @ T_tool_camera
    pts = transform_points(invert_T(T_cam) @ T_part, vertices)
    if pts[:, 2].min() <= 0.01:
        return None
    uv = project_points(pts, cell.describe().camera(camera).intrinsics)
    proj = np.array([uv[:, 0].min(), uv[:, 1].min(), np.ptp(uv[:, 0]), np.ptp(uv[:, 1])])
    if max(abs(proj[2] - w), abs(proj[3] - h)) > 0.1 * max(w, h) + 3:  # a wall or the tool cuts the silhouette
        return None
    return PartView(box, int(full.sum()))


def hog_box(detector: object, rgb: np.ndarray, truth_box: np.ndarray) -> np.ndarray | None:
    """The square box of ``detector``'s detection in ``rgb`` that best overlaps ``truth_box`` (IoU ≥ 0.5), or None."""
    from binpick.perception.boxes import box_iou
    from binpick.perception.hog_detector import detect

    det = detect(detector, rgb)
    if not len(det.boxes):
        return None
    iou = box_iou(det.boxes, truth_box[None])[:, 0]
    k = int(np.argmax(iou))
    return square_box(det.boxes[k]) if iou[k] >= 0.5 else None
