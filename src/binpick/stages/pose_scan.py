"""Seed 001's selection (Alg 1–3) as stages: scan the bin with the eye-in-hand camera, detect, estimate,
drop the occluded, highest first.

:class:`PoseDetections` is the perception on frames (also on image files);
:class:`PoseScan` the sense stage that moves the camera to the scan views first
(one over the bin's centre, or two over its halves when one does not cover the
floor) and merges what the views saw. The loop selects the highest candidate not
at a remembered spot (``candidates_per_look = 1``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Frame
from binpick.control.pose_hierarchy import (
    PoseHierarchyConfig,
    bin_box,
    lowered_views,
    move_camera,
)
from binpick.control.pose_steps import (
    Detect,
    Estimate,
    Occlusion,
    merge_views,
    scan_views,
    unoccluded,
)
from binpick.perception.pose_estimate import PoseEstimate
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Perception, StageContext

__all__ = ["PoseDetections", "PoseScan", "perceive_frame", "pose_candidate"]


def perceive_frame(frame: Frame, detect: Detect, estimate: Estimate, occlusion: Occlusion,
                   close_factor: float) -> tuple[list[PoseEstimate], list[PoseEstimate]]:
    """Detect and estimate every part of one frame: ``(unoccluded estimates, occluded estimates)``."""
    boxes = np.asarray(detect(frame), np.float64).reshape(-1, 4)
    if not len(boxes):
        return [], []
    keep = unoccluded(frame, boxes, occlusion, close_factor)
    estimates = estimate(frame, boxes)
    if len(estimates) != len(boxes):
        raise ValueError(f"the pose estimator returned {len(estimates)} poses for {len(boxes)} boxes; it must "
                         "return one per box (None where it has none)")
    kept = [e for e, k in zip(estimates, keep) if k and e is not None]
    return kept, [e for e, k in zip(estimates, keep) if not k and e is not None]


def pose_candidate(est: PoseEstimate, stage: str, camera: str) -> Candidate:
    """A suction candidate at an estimate's origin along its normal; the estimate in ``extras``."""
    return Candidate.suction(est.p_base_m, est.normal_base, stage, camera=camera,
                             box_xywh=np.asarray(est.box, float), extras={"estimate": est})


@dataclass(frozen=True, eq=False)
class PoseDetections:
    """Perceive stage: every frame's unoccluded estimates, merged over the frames, highest first."""

    detect: Detect
    estimate: Estimate
    occlusion: Occlusion
    cfg: PoseHierarchyConfig
    name: str = "pose_detections"

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> list[Candidate]:
        seen = [perceive_frame(f, self.detect, self.estimate, self.occlusion, self.cfg.close_factor) for f in frames]
        ctx.metric(self.name, views=len(frames), detections=sum(len(k) + len(o) for k, o in seen),
                   occluded=sum(len(o) for _, o in seen))
        merged = merge_views(seen, self.cfg.same_part_radius_m)
        order = sorted(merged, key=lambda e: -float(e.p_base_m[2]))
        return [pose_candidate(e, self.name, self.cfg.camera) for e in order]


class PoseScan:
    """Sense stage of seed 001: the scan views (the camera moved there), then :class:`PoseDetections`.

    The hand-eye transform and the intrinsics are the cell's camera model of ``cfg.camera``."""

    name = "pose_scan"

    def __init__(self, detections: PoseDetections, T_tool_camera: np.ndarray, cfg: PoseHierarchyConfig) -> None:
        self.detections, self.T_tool_camera, self.cfg = detections, np.asarray(T_tool_camera, float), cfg

    def sense(self, ctx: StageContext) -> Perception:
        cell = ctx.need_cell(self.name)
        t0 = time.perf_counter()
        intr = cell.describe().camera(self.cfg.camera).intrinsics
        frames = []
        for T_cam in scan_views(bin_box(cell), intr, self.cfg.scan_height_m, self.cfg.scan_margin_px):
            if move_camera(cell, [T_cam, *lowered_views(T_cam, self.cfg)], self.T_tool_camera, self.cfg):
                frames.append(cell.capture(self.cfg.camera))
        candidates = self.detections.perceive(frames, ctx)
        ctx.metric(self.name, selection_s=time.perf_counter() - t0)
        return Perception(tuple(frames), candidates)
