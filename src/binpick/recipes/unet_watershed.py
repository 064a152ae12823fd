"""Recipe ``unet-watershed`` (seed 002): a 5-class U-Net on the overhead image, watershed instances,
pick points from depth, suction (straight down as the paper, or along the depth's surface normal),
parts sorted by class into the tray."""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.pick_report import AttemptRecord, PickRunReport
from binpick.control.suction_pick import (
    SuctionPickConfig,
    execute_suction_pick,
    lift_to_transit,
    plan_suction_pick,
)
from binpick.errors import CellError
from binpick.models.predictor import Predictor
from binpick.perception.networks import Classify, unet_classes
from binpick.perception.pick_points import (
    CropGeometry,
    PickPointConfig,
    PickTarget,
    pick_targets,
    region_pick_point,
)
from binpick.perception.watershed_instances import WatershedConfig
from binpick.recipes.run_report import bin_empty, finish_report
from binpick.recipes.unet_models import UNetModel, UNetOnboardingConfig
from binpick.synth.bin_roi import Roi, bin_roi_px, crop_padded

__all__ = ["UNetWatershedConfig", "UNetWatershedPicker", "run_unet_watershed", "sort_place_xy"]

log = logging.getLogger(__name__)
DOWN = np.array([0.0, 0.0, 1.0])  # §7.2.3: a 2D planar grasp, the tool straight down


@dataclass(frozen=True)
class UNetWatershedConfig:
    onboarding: UNetOnboardingConfig = field(default_factory=UNetOnboardingConfig)
    watershed: WatershedConfig = field(default_factory=WatershedConfig)
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.01))
    # "down": the paper's 2D planar grasp, tool straight down; "normal": along the surface normal the
    # depth gives around the pick point (a part leaning on another seals only this way).
    approach: Literal["down", "normal"] = "normal"
    max_tilt_deg: float = 50.0  # a steeper normal is not trusted (an edge, a wall): straight down instead
    points: PickPointConfig = field(default_factory=PickPointConfig)
    threads: int = 1  # inference threads
    sort_spacing_m: float = 0.15  # class k is placed this far from class k ± 1 along the tray's x axis
    retry_radius_m: float = 0.02  # a point that failed is not tried again within this radius next cycle
    max_attempts: int = 200
    max_idle_cycles: int = 3  # stop after this many captures in a row without an attempt


def sort_place_xy(place_xy_m: tuple[float, float], class_id: int, n_classes: int,
                  spacing_m: float) -> tuple[float, float]:
    """Where class ``class_id`` (1..n) goes: slots ``spacing_m`` apart along x, centred on ``place_xy_m``."""
    offset = (class_id - (n_classes + 1) / 2) * spacing_m
    return (place_xy_m[0] + offset, place_xy_m[1])


@dataclass(frozen=True)
class Perception:
    """One overhead look: the frame, the crop's class map and instance labels, the targets in pick order."""

    frame: object
    roi: Roi
    class_map: np.ndarray
    labels: np.ndarray
    targets: list[PickTarget]


class UNetWatershedPicker:
    """The recipe's state: the network session, the bin's crop and recently failed points."""

    def __init__(self, cell: Cell, classify: Classify, n_classes: int, cfg: UNetWatershedConfig,
                 bin_geometry: dict) -> None:
        self.cell, self.classify, self.n_classes, self.cfg = cell, classify, n_classes, cfg
        self.bin = bin_geometry
        self.failed: list[np.ndarray] = []

    def look(self) -> Perception:
        frame = self.cell.capture("overhead")
        if frame.depth_m is None:
            from binpick.errors import ConfigError

            raise ConfigError("recipe unet-watershed needs an overhead camera with depth (an RGB-D camera)")
        roi = bin_roi_px(frame.intrinsics, frame.T_base_camera, **self.bin)
        class_map = self.classify(crop_padded(frame.rgb, roi))
        labels, targets = pick_targets(class_map, frame.depth_m, frame.intrinsics, frame.T_base_camera, roi,
                                       self.n_classes, self.cfg.watershed, self.cfg.points)
        return Perception(frame, roi, class_map, labels, targets)

    def candidates(self, seen: Perception) -> list[PickTarget]:
        """Targets in pick order, those near a point that just failed last."""
        def failed_near(t: PickTarget) -> bool:
            return any(np.linalg.norm(t.point_base_m[:2] - f[:2]) < self.cfg.retry_radius_m for f in self.failed)
        return sorted(seen.targets, key=failed_near)  # stable: keeps the height order within each group

    def approach_normal(self, target: PickTarget) -> np.ndarray:
        n = target.normal_base
        if self.cfg.approach == "down" or n is None or n[2] < np.cos(np.radians(self.cfg.max_tilt_deg)):
            return DOWN
        return n

    def pick(self, target: PickTarget):
        """Plan and run a straight-down suction pick of ``target``; None when no pose reaches it."""
        cfg = self.cfg
        plan = plan_suction_pick(self.cell, target.point_base_m, self.approach_normal(target), cfg.pick)
        if plan is None:
            return None
        place = sort_place_xy(cfg.pick.place_xy_m, target.class_id, self.n_classes, cfg.sort_spacing_m)
        outcome = execute_suction_pick(self.cell, plan, dataclasses.replace(cfg.pick, place_xy_m=place))
        self.failed = [] if outcome.success else [*self.failed[-3:], target.point_base_m]
        if not outcome.success:
            self.clear_view()
        return outcome

    def clear_view(self) -> None:
        """Take the arm out of the overhead camera's view (a failed pick leaves it above the bin)."""
        try:
            lift_to_transit(self.cell, self.cfg.pick)
            self.cell.home()
        except CellError as e:
            log.warning("could not take the arm out of the overhead view (%s): the next look may show it", e)


def cell_bin_geometry(cell) -> dict:
    """The bin's inside (for the crop) from the simulated cell's configuration."""
    b = cell.config.bin
    return {"center_xy_m": b.center_xy_m, "inner_size_m": b.inner_size_m, "floor_z_m": b.floor_thickness_m,
            "rim_z_m": b.wall_height_m}


def run_unet_watershed(cell: Cell, truth: GroundTruthSource, model: UNetModel, cfg: UNetWatershedConfig,
                       on_attempt: Callable[[AttemptRecord], None] | None = None,
                       classify: Classify | None = None) -> PickRunReport:
    """Empty the bin with the recipe; ``truth`` only scores (which part, its class, the pick-point error).

    ``classify`` replaces the U-Net (tests drive the rest of the recipe with the true class map).
    """
    classify = classify or unet_classes(Predictor.load(model.model, threads=cfg.threads))
    picker = UNetWatershedPicker(cell, classify, model.n_object_classes, cfg, cell_bin_geometry(cell))
    records: list[AttemptRecord] = []
    idle, stop = 0, "attempt budget spent"
    while len(records) < cfg.max_attempts and not bin_empty(truth):
        t0, s0 = time.perf_counter(), cell.time_s()
        seen = picker.look()
        scene_truth = truth.render_truth("overhead")  # for scoring only; nothing has moved since the capture
        outcome, target = None, None
        for target in picker.candidates(seen):
            outcome = picker.pick(target)
            if outcome is not None:
                break
        if outcome is None:
            idle += 1
            stop = "no_target: no instance found" if not seen.targets else "unreachable: no pick pose for any instance"
            if idle >= cfg.max_idle_cycles:
                break
            continue
        idle = 0
        records.append(_record(len(records) + 1, target, outcome, seen, scene_truth, truth, model, cfg.points,
                               cell, t0, s0))
        if on_attempt:
            on_attempt(records[-1])
    return finish_report(cell, truth, records, stop)


def _record(n: int, target: PickTarget, outcome, seen: Perception, scene_truth: dict, truth: GroundTruthSource,
            model: UNetModel, points: PickPointConfig, cell: Cell, t0: float, s0: float) -> AttemptRecord:
    # The part aimed at: the true instance under the pick pixel when the frame was taken.
    gt_ids = crop_padded(scene_truth["instances"], seen.roi)
    u, v = (round(float(c)) for c in seen.roi.to_crop(np.asarray(target.centre_px)))
    pid = int(gt_ids[v, u]) if 0 <= v < gt_ids.shape[0] and 0 <= u < gt_ids.shape[1] else 0
    names = {p.id: p.name for p in truth.part_states()}
    name = names.get(pid, "?") if pid else "?"
    class_ok = (model.class_of_part.get(name) == target.class_id) if pid else None
    return AttemptRecord(
        attempt=n, part_id=pid or None, part_name=name, success=outcome.success, reason=outcome.reason,
        tilt_deg=_tilt_deg(target.normal_base), sim_s=cell.time_s() - s0, wall_s=time.perf_counter() - t0,
        class_correct=class_ok,
        pick_point_error_mm=pick_point_error_mm(seen, gt_ids, scene_truth["depth_m"], pid, target, points))


def _tilt_deg(normal: np.ndarray | None) -> float:
    return 0.0 if normal is None else float(np.degrees(np.arccos(np.clip(normal[2], -1.0, 1.0))))


def pick_point_error_mm(seen: Perception, gt_ids: np.ndarray, depth_true_m: np.ndarray, pid: int,
                        target: PickTarget, points: PickPointConfig) -> float | None:
    """Distance from the pick point to the same rule applied to the part's true mask and true depth."""
    if not pid:
        return None
    scene = CropGeometry.of(depth_true_m, seen.frame.intrinsics, seen.frame.T_base_camera, seen.roi, points)
    truth = region_pick_point(gt_ids == pid, scene, points)
    return None if truth is None else float(np.linalg.norm(truth[1] - target.point_base_m)) * 1000
