"""Seed 003's perception as stages: Mask R-CNN instances, highest first, and the grasp-angle network's
ranked grasps inside each (:class:`GraspInstances`); the first of them the arm reaches (:class:`ReachableGrasp`).

One candidate per instance: its point is the surface point under the instance's median pixel (the
pile's top comes first: least depth there), its extras the ranked grasps
(:class:`~binpick.perception.grasp_angles.GraspChoice`, the ``candidates`` best (x, y, θ) of
``n_patches`` patches sampled by §IV-B's method 1, 2 or 3). Ranking an instance's patches is the
expensive step, so it happens only when the loop reaches that instance.

Frames and units: base frame, metres, radians; image angles from +u towards +v, modulo π.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame
from binpick.control.jaw_grasp import JawGraspConfig, closing_axis, plan_jaw_grasp
from binpick.geometry.color_depth_map import ColorDepthMap
from binpick.perception.bin_roi import bin_roi_px, crop_padded
from binpick.perception.grasp_pose import depth_at, surface_point
from binpick.perception.grasp_scoring import rank_grasps
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Rejection, StageContext
from binpick.stages.watershed import bin_geometry

__all__ = ["GraspInstances", "ReachableGrasp", "instance_masks"]


def instance_masks(segmenter, frame: Frame, region: BinRegion, score_threshold: float,
                   threads: int) -> list[tuple[np.ndarray, object]]:
    """The segmenter's instances in the frame's bin crop, masks back in full-image pixels: ``(mask, instance)``."""
    import torch

    from binpick.perception.mask_ap import predict_instances

    roi = bin_roi_px(frame.intrinsics, frame.T_base_camera, **bin_geometry(region))
    torch.set_num_threads(threads)
    found = predict_instances(segmenter, crop_padded(frame.rgb, roi), score_threshold)
    H, W = frame.rgb.shape[:2]
    out = []
    for inst in found:
        m = np.zeros((H, W), bool)
        ys, xs = np.nonzero(inst.mask)
        keep = (ys + roi.y >= 0) & (ys + roi.y < H) & (xs + roi.x >= 0) & (xs + roi.x < W)
        m[ys[keep] + roi.y, xs[keep] + roi.x] = True
        if m.any():
            out.append((m, inst))
    return out


def _median_px(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([float(np.median(xs)), float(np.median(ys))])


def _box_xywh(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1], float)


@dataclass(eq=False)
class GraspInstances:
    """Perceive stage of seed 003 on the overhead RGB-D frame.

    Attributes:
        segmenter: the Mask R-CNN model (torch, eval mode).
        scorer: the grasp-angle network's predictor.
        class_names: the part class of each object class id 1..K.
        bin: the bin region (the segmenter's crop).
        cmap: the colour → depth pixel map (eq 1), None when depth is registered to colour.
        sampling, n_patches, candidates, score_threshold, threads: the recipe's settings.
        seed: the patch sampling's random stream starts here (it then runs on over the run).
    """

    segmenter: object
    scorer: object
    class_names: tuple[str, ...]
    bin: BinRegion
    cmap: ColorDepthMap | None
    sampling: Literal["image", "box", "contour"] = "contour"
    n_patches: int = 200
    candidates: int = 20
    score_threshold: float = 0.5
    threads: int = 1
    seed: int = 0
    name: str = "grasp_instances"

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> Iterator[Candidate]:
        frame = frames[0]
        t0 = time.perf_counter()
        found = instance_masks(self.segmenter, frame, self.bin, self.score_threshold, self.threads)
        seg_s = time.perf_counter() - t0
        ctx.add(self.name, "segment_s", seg_s)
        depth = [depth_at(frame, _median_px(m), self.cmap) for m, _ in found]
        order = sorted(range(len(found)), key=lambda k: depth[k] if depth[k] is not None else np.inf)
        return self._candidates(frame, [found[k] for k in order], ctx, seg_s)

    def _candidates(self, frame: Frame, found, ctx: StageContext, seg_s: float) -> Iterator[Candidate]:
        approach = frame.T_base_camera[:3, 2]  # the gripper's z axis is the camera's optical axis (§III-C)
        for mask, inst in found:
            centre = surface_point(frame, _median_px(mask), self.cmap)
            if centre is None:
                continue
            t0 = time.perf_counter()
            region = {"image": None, "box": _box_xywh(mask), "contour": mask}[self.sampling]
            choices = rank_grasps(frame.rgb, region, self.sampling, self.n_patches, self.rng, self.scorer,
                                  self.candidates)
            ctx.metric(self.name, inference_s=seg_s + time.perf_counter() - t0)  # segmentation + patch scoring
            cid = int(inst.class_id)
            name = self.class_names[cid - 1] if 1 <= cid <= len(self.class_names) else None
            yield Candidate(centre, approach, "jaw", self.name, score=float(inst.score), class_name=name,
                            camera=frame.camera, mask=mask, box_xywh=_box_xywh(mask),
                            extras={"choices": choices, "frame": frame, "class_id": cid})


@dataclass(frozen=True, eq=False)
class ReachableGrasp:
    """Refine stage: the first of a candidate's ranked grasps that the arm reaches (eq (1)–(4): the grasp
    pixel → a 3-D point, the image angle → the closing axis), planned; else ``no_reachable_pose``."""

    cfg: JawGraspConfig
    floor_z_m: float
    cmap: ColorDepthMap | None
    name: str = "reachable_grasp"

    def refine(self, candidate: Candidate, ctx: StageContext) -> Candidate | Rejection:
        cell = ctx.need_cell(self.name)
        frame: Frame = candidate.extras["frame"]  # type: ignore[assignment]
        for choice in candidate.extras.get("choices", ()):  # type: ignore[union-attr]
            point = surface_point(frame, choice.uv_px, self.cmap)
            if point is None:
                continue
            closing = closing_axis(choice.theta_rad, choice.uv_px, frame.intrinsics, frame.T_base_camera, point)
            grasp = plan_jaw_grasp(cell, point, candidate.approach_base, closing, self.floor_z_m, self.cfg)
            if grasp is not None:
                return candidate.but(self.name, point_base_m=point, closing_base=closing,
                                     extras={"choice": choice, "jaw_grasp": grasp})
        return Rejection(self.name, "no_reachable_pose: no ranked grasp of the instance is reachable", candidate,
                         remember=False)
