"""Seed 000's second level as a refine stage: the wrist stereo pair servoes over the part.

The tool goes straight down to the standard height over the candidate; the
pair's estimate (eq 23–24 on the segmented silhouettes, the surface from the
dense disparity) moves it until the part's centre is under the middle of the two
lenses or the iteration limit is reached. An estimate that is not trusted (too
steep, too low, or its plane and its centroids' depth apart) is looked at again
from views shifted along and across the baseline. A part that is pickable comes
out as a candidate on its estimated surface, along its estimated normal; else the
arm retracts and the candidate is rejected (``not_in_view``), its spot remembered.

Any candidate works as input: the overhead fix of seed 000, or the instances of
another recipe's perception (the stereo look then refines them).
"""

from __future__ import annotations

import numpy as np

from binpick.control.suction_pick import lift_to_transit
from binpick.control.two_level import TwoLevelConfig, pickable, tilt_deg, trusted
from binpick.errors import CellError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T
from binpick.perception.networks import Segment
from binpick.perception.part_look import PartLook
from binpick.perception.stereo_part import StereoEstimate, locate_in_pair
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Rejection, StageContext
from binpick.stages.overhead_fix import suppressed_discs

__all__ = ["StereoServo"]


class StereoServo:
    """Refines a candidate with the wrist pair (``wrist_left``, ``wrist_right``).

    Args:
        segment: the wrist segmenter (RGB → part probability).
        cfg: the two-level settings: standard height (above the candidate's point), tolerances, second
            looks, the part's lowest plausible height (``min_part_z_m``), the transit height (``pick``).
        part_look: the part's size and colour; None: every silhouette counts.
    """

    name = "stereo_servo"

    def __init__(self, segment: Segment, cfg: TwoLevelConfig, part_look: PartLook | None = None) -> None:
        self.segment, self.cfg, self.part_look = segment, cfg, part_look

    def refine(self, candidate: Candidate, ctx: StageContext) -> Candidate | Rejection:
        cfg = self.cfg
        est, iterations, errors = self.servo(candidate.point_base_m.copy(), ctx)
        looks = 0
        if est is not None and not trusted(est, cfg):
            again, looks = self.look_again(est, ctx)
            est = est if again is None else again  # no better view: the servo's own, if pickable, is tried
        ctx.metric(self.name, iterations=iterations + looks, second_looks=looks,
                   servo_error_mm=round(errors[-1] * 1000, 2) if errors else None)
        if est is not None and pickable(est, cfg):
            ctx.metric(self.name, tilt_deg=round(tilt_deg(est), 2))
            return candidate.but(self.name, point_base_m=est.point_base_m, approach_base=-est.normal_base,
                                 camera="wrist_left", extras={"estimate": est})
        # No part in the wrist view (or it leans too steeply, or lies flat on the floor like a stain).
        self._retract(ctx)
        return Rejection(self.name, "not_in_view: the wrist pair saw no flat-enough part at the candidate",
                         candidate, avoid_at=candidate.point_base_m if est is None else est.point_base_m)

    def servo(self, target: np.ndarray, ctx: StageContext) -> tuple[StereoEstimate | None, int, tuple[float, ...]]:
        """Servo over the part until centred: ``(estimate, iterations, lateral errors)``."""
        cell, cfg = ctx.need_cell(self.name), self.cfg
        errors: list[float] = []
        est = None
        for iteration in range(1, cfg.max_iterations + 1):
            if not self.move_above(target, ctx):
                return est, iteration - 1, tuple(errors)
            est = self.stereo(ctx)
            if est is None:
                return None, iteration, tuple(errors)
            errors.append(float(np.linalg.norm(est.point_base_m[:2] - cell.tool_pose()[:2, 3])))
            if errors[-1] <= cfg.servo_tol_m:
                return est, iteration, tuple(errors)
            target = est.point_base_m.copy()
        return est, cfg.max_iterations, tuple(errors)

    def look_again(self, est: StereoEstimate, ctx: StageContext) -> tuple[StereoEstimate | None, int]:
        """A trusted estimate of the same part from views shifted ``second_look_m`` along, then across, the
        stereo baseline (None when no view gives one), and how many views were taken."""
        shift = self.cfg.second_look_m
        if shift <= 0:
            return None, 0
        R_base_tool = ctx.need_cell(self.name).tool_pose()[:3, :3]
        looks = 0
        for direction in (R_base_tool[:, 0], -R_base_tool[:, 0], R_base_tool[:, 1], -R_base_tool[:, 1]):
            if not self.move_above(est.point_base_m + shift * np.r_[direction[:2], 0.0], ctx):
                continue
            looks += 1
            again = self.stereo(ctx, expected_base_m=est.point_base_m)
            if (again is not None and trusted(again, self.cfg)
                    and np.linalg.norm(again.point_base_m[:2] - est.point_base_m[:2]) < self.cfg.repeat_radius_m):
                return again, looks
        return None, looks

    def stereo(self, ctx: StageContext, expected_base_m: np.ndarray | None = None) -> StereoEstimate | None:
        """The pair's estimate of the part nearest ``expected_base_m`` (default: on the tool axis at the
        standard height below the tool), skipping the loop's remembered failures."""
        cell = ctx.need_cell(self.name)
        left, right = cell.capture("wrist_left"), cell.capture("wrist_right")
        expected = (cell.tool_pose()[:3, 3] - np.array([0.0, 0.0, self.cfg.standard_height_m])
                    if expected_base_m is None else np.asarray(expected_base_m, float))
        return locate_in_pair(left, right, self.segment(left.rgb), self.segment(right.rgb), expected,
                              self.cfg.stereo, self.part_look, self.cfg.look,
                              suppressed_discs(ctx))

    def move_above(self, point: np.ndarray, ctx: StageContext) -> bool:
        """Tool straight down at the standard height over ``point``; False when unreachable."""
        cell = ctx.need_cell(self.name)
        T = make_T(R_TOOL_DOWN, np.r_[point[:2], point[2] + self.cfg.standard_height_m])
        T_ok = cell.reachable_tool_pose(T, yaw_search=True)
        if T_ok is None:
            return False
        try:
            cell.move_tool(T_ok, self.cfg.move_speed_m_s)
        except CellError:
            return False
        cell.wait(self.cfg.settle_s)
        return True

    def _retract(self, ctx: StageContext) -> None:
        cell = ctx.need_cell(self.name)
        try:
            lift_to_transit(cell, self.cfg.pick)
        except CellError:
            cell.home()
