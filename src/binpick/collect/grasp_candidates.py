"""Where a self-supervised grasp is tried (seed 003 §III-B): a pixel inside a part, a random angle.

The collector's heuristic, not a label (success is decided by the gripper's
sensor): the regions to try come from the label source's instance masks where
there is one (parts at least ``min_visible_fraction`` visible), else from the
depth image alone (:func:`targets_from_depth`: what stands above the bin floor,
split into connected regions). A grasp point is drawn inside one region
(sampling method 3, the paper's) with an angle in ``[0, π)``; its 3-D point
comes from the depth image (:func:`~binpick.perception.grasp_pose.surface_point`).

Frames and units: base frame, metres; image pixels ``(u, v)``; angles from +u towards +v.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Cell, Frame
from binpick.collect.grasp_config import CAMERA, GraspAttemptConfig
from binpick.collect.labels import LabelSource
from binpick.control.jaw_grasp import JawGrasp, closing_axis, plan_jaw_grasp
from binpick.geometry.camera import backproject, undistort_pixels
from binpick.geometry.transforms import transform_points
from binpick.perception.grasp_angles import angle_to_bin
from binpick.perception.grasp_patches import crop_patches, sample_grasp_points
from binpick.perception.grasp_pose import frame_color_depth_map, surface_point

__all__ = ["DrawnGrasp", "GraspTargets", "MIN_HEIGHT_M", "MIN_REGION_PX", "WALL_MARGIN_M", "draw_grasp", "draw_and_plan",
           "targets_from_depth", "targets_from_labels"]

MIN_REGION_PX = 20
"""Regions of at most this many pixels are not tried (a sliver of a part, depth speckle)."""
MIN_HEIGHT_M = 0.008
"""Without labels: what stands at least this high above the bin floor is a part (≈ 5 σ of the depth noise at 1 m)."""
WALL_MARGIN_M = 0.01
"""Without labels: points this near the bin's walls are left out (the walls' inner faces)."""


@dataclass(frozen=True, eq=False)
class GraspTargets:
    """Regions to try in one overhead frame.

    Attributes:
        instances: ``(H, W)`` int region id per colour pixel (0: none): part ids, or depth regions.
        candidates: the region ids that may be tried, ascending.
        names: region id → part type name (None for depth regions).
    """

    instances: np.ndarray
    candidates: tuple[int, ...]
    names: dict[int, str | None]


def targets_from_labels(labels: LabelSource, min_visible_fraction: float) -> GraspTargets:
    """The parts at least ``min_visible_fraction`` visible and more than :data:`MIN_REGION_PX` pixels big."""
    vis, ids = labels.visibility(CAMERA), labels.instances(CAMERA)
    names = {p.id: p.name for p in labels.part_states()}
    candidates = sorted(pid for pid, v in vis.items() if v.visible_fraction >= min_visible_fraction
                        and np.count_nonzero(ids == pid) > MIN_REGION_PX)
    return GraspTargets(ids, tuple(int(c) for c in candidates), names)


def targets_from_depth(frame: Frame, bin_region: BinRegion) -> GraspTargets:
    """The connected regions of colour pixels whose depth reading stands :data:`MIN_HEIGHT_M` above the
    bin floor, over the bin's inside (:data:`WALL_MARGIN_M` from its walls), with the holes in the depth
    they close over: no labels needed."""
    H, W = frame.rgb.shape[:2]
    v, u = np.mgrid[0:H, 0:W]
    uv = np.column_stack([u.ravel(), v.ravel()]).astype(np.float64)
    cmap = frame_color_depth_map(frame)
    uv_d = cmap.apply(undistort_pixels(uv, frame.intrinsics)) if cmap is not None else uv
    depth = frame.depth_m
    Hd, Wd = depth.shape
    ud, vd = np.round(uv_d[:, 0]).astype(int), np.round(uv_d[:, 1]).astype(int)
    inside = (ud >= 0) & (ud < Wd) & (vd >= 0) & (vd < Hd)
    z = np.where(inside, depth[np.clip(vd, 0, Hd - 1), np.clip(ud, 0, Wd - 1)], 0.0)
    valid = inside & np.isfinite(z) & (z > 0)
    p_base = transform_points(frame.T_base_camera, backproject(uv, np.where(valid, z, 1.0), frame.intrinsics))
    above = valid & (p_base[:, 2] > bin_region.floor_z_m + MIN_HEIGHT_M) & \
        bin_region.contains_xy(p_base, WALL_MARGIN_M)
    above = above.reshape(H, W)
    # a hole in the depth (speckle, a dropout along the part's outline) inside or at the edge of a part is
    # part of it: closing the regions, pixels without a reading only (a measured floor pixel stays floor)
    closed = cv2.morphologyEx(above.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8)).astype(bool)
    above |= closed & ~valid.reshape(H, W)
    n, regions = cv2.connectedComponents(above.astype(np.uint8), connectivity=8)
    sizes = np.bincount(regions.ravel(), minlength=n)
    candidates = tuple(k for k in range(1, n) if sizes[k] > MIN_REGION_PX)
    return GraspTargets(regions.astype(np.int32), candidates, {k: None for k in candidates})


@dataclass(frozen=True, eq=False)
class DrawnGrasp:
    """A drawn grasp: pixel ``uv_px`` ``(2,)``, angle ``theta_rad``, the ``(S, S, 3)`` patch centred on it,
    its base-frame ``point_m`` ``(3,)`` (None where the depth image has no reading), and its label fields."""

    uv_px: np.ndarray
    theta_rad: float
    patch: np.ndarray
    point_m: np.ndarray | None
    fields: dict


def draw_grasp(rng: np.random.Generator, targets: GraspTargets, frame: Frame,
               cfg: GraspAttemptConfig) -> DrawnGrasp | None:
    """A region drawn among the candidates, a pixel inside it (``cfg.margin_px`` from its contour) and an
    angle, from ``rng`` in that order; None when there is no candidate."""
    if not targets.candidates:
        return None
    pid = int(targets.candidates[int(rng.integers(len(targets.candidates)))])
    ids = targets.instances
    uv = sample_grasp_points("contour", 1, rng, ids.shape, mask=ids == pid, margin_px=cfg.margin_px)[0]
    theta = float(rng.uniform(0.0, np.pi))
    fields = {"part": targets.names.get(pid), "part_id": pid, "uv_px": [float(uv[0]), float(uv[1])],
              "theta_rad": theta, "angle_bin": int(angle_to_bin(theta))}
    patch = crop_patches(frame.rgb, uv[None], cfg.patch_px)[0]
    return DrawnGrasp(uv, theta, patch, surface_point(frame, uv), fields)


def draw_and_plan(i: int, rng: np.random.Generator, targets: GraspTargets, frame: Frame, cfg: GraspAttemptConfig,
                  cell: Cell, floor_z_m: float, label: dict, write, before_plan=lambda: None
                  ) -> tuple[DrawnGrasp, JawGrasp] | None:
    """Draw attempt ``i``'s grasp (:func:`draw_grasp`) and plan it (the camera's optical axis is the tool's
    z axis, §III-C); an attempt that cannot be tried is written as skipped (``no_visible_part``,
    ``no_depth``, ``unreachable``) and gives None. ``label`` gains the drawn fields; ``before_plan`` runs
    between the two (a staged scene is restored there)."""
    drawn = draw_grasp(rng, targets, frame, cfg)
    if drawn is None:
        write(i, None, {**label, "skipped": "no_visible_part"})
        return None
    label.update(drawn.fields)
    if drawn.point_m is None:
        write(i, drawn.patch, {**label, "skipped": "no_depth"})
        return None
    before_plan()
    closing = closing_axis(drawn.theta_rad, drawn.uv_px, frame.intrinsics, frame.T_base_camera, drawn.point_m)
    grasp = plan_jaw_grasp(cell, drawn.point_m, frame.T_base_camera[:3, 2], closing, floor_z_m, cfg.grasp)
    if grasp is None:
        write(i, drawn.patch, {**label, "skipped": "unreachable"})
        return None
    return drawn, grasp
