"""Recipe ``selfsup-grasp`` (seed 003): Mask R-CNN instances, grasp-angle patches inside the contour,
a 3-D grasp from depth, parallel-jaw picking.

One cycle (§III, Fig. 1):

1. the overhead RGB-D frame, cropped to the bin (the segmenter's training crop);
2. instance segmentation (:func:`binpick.perception.mask_ap.predict_instances`); the target is the
   highest instance (least depth at its mask's median: the top of the pile) not recently failed;
3. ``n_patches`` grasp points sampled in it (§IV-B method 1, 2 or 3; default 3, the contour), each
   scored at 18 angles by the self-supervised network; the best (x, y, θ)
   (:func:`binpick.perception.grasp_scoring.choose_grasp`);
4. eq (1)–(4): the grasp pixel → a 3-D point (:func:`binpick.perception.grasp_pose.surface_point`),
   the image angle → the closing axis; the tool's z axis is the camera's optical axis;
5. :func:`binpick.control.jaw_grasp.execute_jaw_grasp`: descend, close, lift, grip check, tray.

Stops when the bin is empty (ground truth only decides when to stop and scores), when nothing is
segmented, or after ``max_idle_cycles`` cycles in a row without a pick.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.jaw_grasp import (
    JawGrasp,
    JawGraspConfig,
    closing_axis,
    execute_jaw_grasp,
    plan_jaw_grasp,
)
from binpick.control.pick_report import AttemptRecord, PickRunReport
from binpick.errors import CellError, ConfigError
from binpick.perception.grasp_angles import GraspChoice
from binpick.perception.grasp_pose import surface_point
from binpick.recipes.run_report import bin_empty, finish_report
from binpick.recipes.selfsup_models import SelfSupModels, SelfSupOnboardingConfig
from binpick.synth.bin_roi import Roi, bin_roi_px, crop_padded

__all__ = ["SelfSupGraspConfig", "GraspTarget", "SelfSupGrasper", "run_selfsup_grasp"]

Say = Callable[[str], None]
CAMERA = "overhead"


@dataclass(frozen=True)
class SelfSupGraspConfig:
    """The recipe (lengths m, angles rad).

    Attributes:
        sampling: §IV-B's method: ``"image"`` (1), ``"box"`` (2) or ``"contour"`` (3, the paper's).
        n_patches: patches scored per grasp (Table 4: 200).
        candidates: the best this many (position, attitude) pairs are tried in turn when the best is out of
            the arm's reach (near a wall, say), in each instance, before the next instance is.
        score_threshold: instances below this segmentation score are ignored.
        retry_radius_m, retry_cycles: a grasp that failed makes its instance the last choice for this
            many cycles (within this radius); it has often moved.
        max_attempts, max_idle_cycles: budgets (the run stops after ``max_idle_cycles`` failed grasps in a row).
        threads: inference threads.
        seed: patch sampling draws from it.
    """

    onboarding: SelfSupOnboardingConfig = field(default_factory=SelfSupOnboardingConfig)
    sampling: Literal["image", "box", "contour"] = "contour"
    n_patches: int = 200
    candidates: int = 20
    score_threshold: float = 0.5
    grasp: JawGraspConfig = field(default_factory=JawGraspConfig)
    retry_radius_m: float = 0.03
    retry_cycles: int = 3
    max_attempts: int = 200
    max_idle_cycles: int = 4
    threads: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.n_patches <= 10_000:
            raise ConfigError(f"n_patches must be in 1..10000 (Table 4: 50–1000), got {self.n_patches}")


@dataclass(frozen=True, eq=False)
class GraspTarget:
    """One planned grasp: the instance it is in (full-image mask), the network's choice, the 3-D point."""

    mask: np.ndarray
    class_id: int
    choice: GraspChoice
    point_m: np.ndarray
    closing: np.ndarray
    grasp: JawGrasp
    seconds: float  # segmentation, patch scoring and planning wall time


class SelfSupGrasper:
    """The recipe's state: the two networks, the bin's crop geometry and recently failed spots."""

    def __init__(self, cell: Cell, models: SelfSupModels, cfg: SelfSupGraspConfig, bin_geometry: dict) -> None:
        from binpick.models.predictor import Predictor
        from binpick.models.storage import load_model

        self.cell, self.cfg, self.bin = cell, cfg, bin_geometry
        self.segmenter = load_model(models.segmenter)
        self.scorer = Predictor.load(models.grasp, threads=cfg.threads)
        self.rng = np.random.default_rng(cfg.seed)
        self.cmap = models.color_depth_map()  # eq (1) as calibrated; None: depth registered to colour
        self.failed: list[tuple[np.ndarray, int]] = []  # (xy, cycles left)

    def instances(self, frame) -> tuple[Roi, list]:
        """The frame's bin crop and the segmenter's instances in it, masks back in full-image pixels."""
        import torch

        from binpick.perception.mask_ap import predict_instances

        roi = bin_roi_px(frame.intrinsics, frame.T_base_camera, **self.bin)
        torch.set_num_threads(self.cfg.threads)
        found = predict_instances(self.segmenter, crop_padded(frame.rgb, roi), self.cfg.score_threshold)
        H, W = frame.rgb.shape[:2]
        full = []
        for inst in found:
            m = np.zeros((H, W), bool)
            ys, xs = np.nonzero(inst.mask)
            keep = (ys + roi.y >= 0) & (ys + roi.y < H) & (xs + roi.x >= 0) & (xs + roi.x < W)
            m[ys[keep] + roi.y, xs[keep] + roi.x] = True
            if m.any():
                full.append((m, inst))
        return roi, full

    def target(self, frame) -> GraspTarget | None:
        """The grasp to try: instances highest first (recently failed ones last), in each the network's
        ``candidates`` best (position, attitude) pairs in turn, the first the arm reaches; None when none is."""
        from binpick.perception.grasp_scoring import rank_grasps

        t0 = time.perf_counter()
        _, found = self.instances(frame)
        depth = [self._median_depth(frame, m) for m, _ in found]
        order = sorted(range(len(found)), key=lambda k: (self._recently_failed(frame, found[k][0]), depth[k]))
        for k in order:
            mask, inst = found[k]
            region = {"image": None, "box": _box_xywh(mask), "contour": mask}[self.cfg.sampling]
            for choice in rank_grasps(frame.rgb, region, self.cfg.sampling, self.cfg.n_patches, self.rng, self.scorer,
                                      self.cfg.candidates):
                point = surface_point(frame, choice.uv_px, self.cmap)
                if point is None:
                    continue
                closing = closing_axis(choice.theta_rad, choice.uv_px, frame.intrinsics, frame.T_base_camera, point)
                grasp = plan_jaw_grasp(self.cell, point, frame.T_base_camera[:3, 2], closing, self.bin["floor_z_m"],
                                       self.cfg.grasp)
                if grasp is not None:
                    return GraspTarget(mask, int(inst.class_id), choice, point, closing, grasp,
                                       time.perf_counter() - t0)
        return None

    def pick(self, target: GraspTarget):
        """Run the planned grasp to the tray."""
        outcome = execute_jaw_grasp(self.cell, target.grasp, self.cfg.grasp)
        if not outcome.success:
            self._fail(target)
        self._clear_view()
        return outcome

    def tick(self) -> None:
        self.failed = [(xy, n - 1) for xy, n in self.failed if n > 1]

    def _fail(self, target: GraspTarget) -> None:
        self.failed.append((np.asarray(target.point_m[:2], float), self.cfg.retry_cycles))

    def _recently_failed(self, frame, mask: np.ndarray) -> bool:
        if not self.failed:
            return False
        ys, xs = np.nonzero(mask)
        p = surface_point(frame, np.array([float(np.median(xs)), float(np.median(ys))]), self.cmap)
        return p is not None and any(np.linalg.norm(p[:2] - xy) < self.cfg.retry_radius_m for xy, _ in self.failed)

    def _median_depth(self, frame, mask: np.ndarray) -> float:
        from binpick.perception.grasp_pose import depth_at

        ys, xs = np.nonzero(mask)
        z = depth_at(frame, np.array([float(np.median(xs)), float(np.median(ys))]), self.cmap)
        return z if z is not None else np.inf

    def _clear_view(self) -> None:
        try:
            self.cell.home()
        except CellError:
            pass


def _box_xywh(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1], float)


def run_selfsup_grasp(cell: Cell, truth: GroundTruthSource, models: SelfSupModels, cfg: SelfSupGraspConfig,
                      on_attempt: Callable[[AttemptRecord], None] | None = None, bin_geometry: dict | None = None
                      ) -> PickRunReport:
    """Empty the bin with the recipe; ``truth`` only says when the bin is empty and scores each attempt
    (the part nearest the grasp point)."""
    from binpick.recipes.unet_watershed import cell_bin_geometry

    grasper = SelfSupGrasper(cell, models, cfg, bin_geometry or cell_bin_geometry(cell))
    names = {p.id: p.name for p in truth.part_states()}
    class_of = models.class_of_part
    records: list[AttemptRecord] = []
    idle, stop = 0, "attempt budget spent"  # idle: attempts in a row without a pick
    cell.home()
    while len(records) < cfg.max_attempts:
        if bin_empty(truth):
            stop = "bin empty"
            break
        grasper.tick()
        t_wall, t_sim = time.perf_counter(), cell.time_s()
        frame = cell.capture(CAMERA)
        target = grasper.target(frame)
        if target is None:
            stop = "stuck: no instance with a reachable grasp (or nothing segmented)"
            break
        pid = _part_at(truth, target.point_m)
        outcome = grasper.pick(target)
        records.append(AttemptRecord(
            attempt=len(records) + 1, part_id=pid, part_name=names.get(pid, "?") if pid else "?",
            success=outcome.success, reason=outcome.reason, tilt_deg=0.0, sim_s=cell.time_s() - t_sim,
            wall_s=time.perf_counter() - t_wall, inference_s=target.seconds,
            class_correct=class_of.get(names.get(pid, "")) == target.class_id if pid else None))
        if on_attempt:
            on_attempt(records[-1])
        idle = 0 if outcome.success else idle + 1
        if idle >= cfg.max_idle_cycles:
            stop = f"stuck: {idle} grasps in a row failed"
            break
    return finish_report(cell, truth, records, stop)


def _part_at(truth: GroundTruthSource, point_m: np.ndarray) -> int | None:
    """The in-bin part whose centre is nearest the grasp point (ground truth, for scoring only)."""
    parts = [p for p in truth.part_states() if p.status == "in_bin"]
    if not parts:
        return None
    return min(parts, key=lambda p: float(np.linalg.norm(p.T_world_part[:3, 3] - point_m))).id

