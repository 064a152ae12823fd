"""Seed 001's picking and aligning (Alg 3–5) as refine stages.

:class:`UpsideDown` rejects a part whose estimated normal points down (§5.1: reported and left; its
spot is not selected again for a while). :class:`PoseAlign` moves the eye-in-hand camera straight down
``above_m`` over the estimate (Alg 3), then aligns it along the estimated normal (Alg 5, at most
``max_align_iterations``): one capture, the tracked part found again in image space (a neighbour that
the closer view shows lying on it is tracked instead), its pose re-estimated and fused with the loop's
last few estimates; aligned when the camera already is where that estimate asks for. The loop's
``tries_per_candidate`` (3) repeats it after a failed pick or a failed alignment, from the latest
estimate (Alg 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.control.pose_hierarchy import (
    Alignment,
    PoseHierarchyConfig,
    bin_box,
    lowered_views,
    move_camera,
)
from binpick.control.pose_steps import (
    R_LOOK_DOWN,
    Detect,
    Estimate,
    Occlusion,
    alignment_error,
    alignment_pose,
    fuse_estimates,
    is_upside_down,
    lying_on,
    track_detection,
)
from binpick.geometry.transforms import make_T
from binpick.perception.pose_estimate import PoseEstimate
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Rejection, StageContext
from binpick.stages.pose_scan import pose_candidate

__all__ = ["UpsideDown", "PoseAlign"]


@dataclass(frozen=True, eq=False)
class UpsideDown:
    """Rejects a candidate whose pose estimate's normal has base z at or below ``max_z`` (§5.1)."""

    max_z: float = 0.0
    name: str = "upside_down"

    def refine(self, candidate: Candidate, ctx: StageContext) -> Candidate | Rejection:
        est: PoseEstimate = candidate.extras["estimate"]  # type: ignore[assignment]
        if not is_upside_down(est, self.max_z):
            return candidate
        x, y, _ = est.p_base_m
        return Rejection(self.name, f"upside_down: the part at ({x:.3f}, {y:.3f}) m lies upside down (estimated "
                                    f"normal z {est.normal_base[2]:+.2f}); left in the bin, remove it by hand",
                         candidate, retry=False)


class PoseAlign:
    """Refine stage: prepare for the pick and align the camera on the part (Alg 3 and 5)."""

    name = "align"

    def __init__(self, detect: Detect, estimate: Estimate, occlusion: Occlusion, T_tool_camera: np.ndarray,
                 cfg: PoseHierarchyConfig) -> None:
        self.detect, self.estimate, self.occlusion, self.cfg = detect, estimate, occlusion, cfg
        self.T_tool_camera = np.asarray(T_tool_camera, float)

    def refine(self, candidate: Candidate, ctx: StageContext) -> Candidate | Rejection:
        est: PoseEstimate = candidate.extras["estimate"]  # type: ignore[assignment]
        ctx.add(self.name, "tries", 1)
        if not self.prepare_for_pick(est, ctx):
            ctx.add(self.name, "aligning_iterations", 0)
            return Rejection(self.name, "unreachable: no reachable camera pose above the part", candidate)
        alignment = self.align(est, ctx)
        ctx.add(self.name, "aligning_iterations", alignment.iterations)
        aligned = pose_candidate(alignment.estimate, self.name, self.cfg.camera)
        if not alignment.aligned:
            return Rejection(self.name, alignment.reason, aligned)
        return aligned

    def prepare_for_pick(self, estimate: PoseEstimate, ctx: StageContext) -> bool:
        """Alg 3: the camera straight down ``above_m`` over the estimate (clamped into the bin; lower where
        out of reach); False when no such view is reachable."""
        cell = ctx.need_cell(self.name)
        box = bin_box(cell)
        xy = np.clip(np.asarray(estimate.p_base_m[:2], float), np.asarray(box.lo[:2]), np.asarray(box.hi[:2]))
        T = make_T(R_LOOK_DOWN, np.r_[xy, float(estimate.p_base_m[2]) + self.cfg.above_m])
        return move_camera(cell, [T, *lowered_views(T, self.cfg)], self.T_tool_camera, self.cfg)

    def align(self, estimate: PoseEstimate, ctx: StageContext) -> Alignment:
        """Alg 4's aligning loop: :meth:`align_gripper` until aligned or ``max_align_iterations``."""
        est, history = estimate, []
        for j in range(1, self.cfg.max_align_iterations + 1):
            new, aligned = self.align_gripper(est, history, ctx)
            if new is None:
                return Alignment(est, j, False, "lost: the part is no longer detected near its last estimate")
            est = new
            if aligned:
                return Alignment(est, j, True)
        return Alignment(est, self.cfg.max_align_iterations, False,
                         f"unreachable: not aligned within {self.cfg.max_align_iterations} iterations")

    def align_gripper(self, estimate: PoseEstimate, history: list[PoseEstimate], ctx: StageContext
                      ) -> tuple[PoseEstimate | None, bool]:
        """Alg 5, one iteration: ``(new estimate or None when the part is lost, aligned)``; this iteration's
        estimate is appended to ``history`` (the loop's earlier estimates of the part)."""
        cell, cfg = ctx.need_cell(self.name), self.cfg
        frame = cell.capture(cfg.camera)
        boxes = np.asarray(self.detect(frame), np.float64).reshape(-1, 4)
        estimates = self.estimate(frame, boxes) if len(boxes) else []
        gate = cfg.first_track_box_fraction if not history else cfg.track_box_fraction
        i = track_detection(frame, estimates, estimate, gate)
        if i is None:
            return None, False
        top = lying_on(frame, boxes, i, self.occlusion, cfg.close_factor)
        if top is not None and estimates[top] is not None:
            # The closer view shows a neighbour lying on the tracked part (the scan's classifier missed
            # it): that neighbour is the one to pick; the earlier estimates were of another part.
            i = top
            history.clear()
        history.append(estimates[i])
        est = fuse_estimates(history[-cfg.fuse_last:], frame.T_base_camera)
        err_m, err_deg = alignment_error(frame.T_base_camera, est, cfg.delta_m)
        if err_m <= cfg.align_tol_m and err_deg <= cfg.align_tol_deg:
            return est, True
        move_camera(cell, [alignment_pose(est, cfg.delta_m, frame.T_base_camera[:3, 0])], self.T_tool_camera, cfg)
        return est, False
