"""Seed 000's two-level controller (§3, §4.3): coarse overhead fix, fine stereo servo, suction pick.

One cycle: locate a part on the overhead image (the CFN, then the part-like
silhouette nearest its answer that the wrist segmenter finds on windows tiled
over the bin: :mod:`binpick.perception.overhead_refine`),
wait until that fix is motionless (< 12 mm over 1 s) → move
the tool to the standard height above it → servo on the wrist-pair estimate
until the part's centre is under the middle of the two lenses (or the
iteration limit) → descend along the estimated surface normal with the
vacuum on → verify, lift, place, return. If the wrist pair sees no part,
retract and restart the first level with that spot masked out.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from binpick.cell.interface import Cell, Frame
from binpick.control.suction_pick import SuctionPickConfig, execute_suction_pick, lift_to_transit, plan_suction_pick
from binpick.errors import CellError, ConfigError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T
from binpick.perception.motionless import is_motionless
from binpick.perception.networks import Locate, Segment
from binpick.perception.overhead_locate import OverheadFix, Suppressed, locate_on_plane, suppress_regions
from binpick.perception.overhead_refine import RefineConfig, refine_on_overhead
from binpick.perception.part_look import LookConfig, PartLook
from binpick.perception.stereo_part import StereoConfig, StereoEstimate, locate_in_pair

log = logging.getLogger(__name__)

__all__ = ["TwoLevelConfig", "CycleResult", "TwoLevelController", "run_cycles", "tilt_deg"]


@dataclass(frozen=True)
class TwoLevelConfig:
    """Settings of the two-level controller (lengths in metres, times in seconds)."""

    # The first level's working plane: the top of a part lying flat (the bin floor plus the part's height, from
    # the photo session: the silhouettes seen from above are mostly that face). None: from the photos.
    plane_z_m: float | None = None
    # A stereo estimate lower than this is a stain or a flat interferent on the floor, not the part (which
    # stands at least half its flat height above it). None: from the photos, like ``plane_z_m``.
    min_part_z_m: float | None = None
    standard_height_m: float = 0.30  # tool above the part for the wrist view (seed 000 §4.3.1)
    still_window_s: float = 1.0  # §3: motionless = moved < still_tol_m over still_window_s
    still_tol_m: float = 0.012
    still_period_s: float = 0.25
    still_timeout_s: float = 5.0
    servo_tol_m: float = 0.003  # lateral error under which the part counts as centred
    max_iterations: int = 8  # servo iterations per attempt (seed 000: mean 3.5, max 8)
    max_relocations: int = 4  # first-level restarts per cycle when the pair sees no part (or only tilted ones)
    # A part whose stereo normal is steeper than this is left for a later cycle (its spot masked like a failed
    # one): the suction lip seals only within about 6° of the face, and in the cell tilted approaches along the
    # estimated normal sealed 0 of 7 times (every pick at an estimated tilt under 5° sealed but 6 of 94).
    max_tilt_deg: float = 6.0
    # An estimate whose fitted plane lies further than this from the two centroids' own depth (eq 24) is
    # looked at again: one of the two is wrong. In the cell, right estimates stayed within 7 mm; 13-19 mm came
    # with flat parts put 35 mm high, and with parts tilted 20-43° seen as flat from a second view (which did
    # not seal); 28 mm and more with a wrong pairing of centroids under a right plane. Where no other view
    # agrees, the first estimate stands.
    max_plane_offset_m: float = 0.010
    # An estimate that is not trusted (too steep, too low, or its two depths apart) is looked at again from views
    # shifted this far along and across the stereo baseline; the first trusted one of the same part is taken
    # (0: no second looks). In weak light the view from straight above put some flat parts 35 mm too high and
    # 11-21° tilted, view after view (14 of 144 parts stayed in the bins); a view 4 cm along the baseline saw
    # them right.
    second_look_m: float = 0.04
    repeat_radius_m: float = 0.03  # a fix this close to one already tried counts as the same spot
    suppress_radius_m: float = 0.035
    suppress_cycles: int = 4  # how long a failed spot stays masked
    move_speed_m_s: float = 0.6
    settle_s: float = 0.15  # wait after each servo move before the next capture
    refine: RefineConfig = field(default_factory=RefineConfig)
    look: LookConfig = field(default_factory=LookConfig)  # how closely a silhouette must match the part photos
    stereo: StereoConfig = field(default_factory=StereoConfig)
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.03))


@dataclass(frozen=True)
class CycleResult:
    """What one cycle did: the record a recipe report keeps per attempt."""

    attempted: bool  # False: nothing was found (no pick was tried)
    success: bool
    reason: str
    iterations: int  # second-level servo iterations
    relocations: int  # first-level restarts (part not in the wrist view)
    first_level: OverheadFix | None
    estimate: StereoEstimate | None
    first_level_s: float  # wall time of the first level, motionless check included
    servo_errors_m: tuple[float, ...]  # lateral error at each iteration


class TwoLevelController:
    """Picks one part per :meth:`cycle` through a cell and the two networks."""

    def __init__(self, cell: Cell, locate: Locate, segment: Segment, cfg: TwoLevelConfig,
                 overhead_background: np.ndarray | None = None, part_look: PartLook | None = None) -> None:
        """``part_look``: the part's size and colour from its photos; without it the first level is the CFN
        alone (the fine step needs it to tell the part from other objects)."""
        if cfg.plane_z_m is None:
            raise ConfigError("the two-level controller needs its working plane: set TwoLevelConfig.plane_z_m "
                              "(--set controller.plane_z_m=<metres>), or build it with "
                              "binpick.recipes.two_level.build_controller, which reads it from the photos")
        self.cell, self.locate, self.segment, self.cfg = cell, locate, segment, cfg
        self.background = overhead_background
        self.part_look = part_look
        self._suppressed: list[tuple[Suppressed, int]] = []  # (disc, cycles left)

    # ------------------------------------------------------------------ cycle
    def cycle(self) -> CycleResult:
        """Locate, servo and pick one part."""
        self._age_suppressed()
        relocations, fix, t_first = 0, None, 0.0
        tried: list[np.ndarray] = []
        scan = iter(self.scan_points())
        while relocations <= self.cfg.max_relocations:
            t0 = time.perf_counter()
            fix = self.first_level()
            t_first += time.perf_counter() - t0
            if fix is None:
                return CycleResult(False, False, "not_found: the first level found no motionless part",
                                   0, relocations, None, None, t_first, ())
            if any(np.linalg.norm(fix.point_base_m[:2] - t) < self.cfg.repeat_radius_m for t in tried):
                # The CFN's single output keeps landing where the pair saw nothing (between
                # parts, off the bin): look with the pair itself, over the bin in turn.
                xy = next(scan, None)
                if xy is None:
                    break
                fix = dataclasses.replace(fix, point_base_m=np.r_[xy, self.cfg.plane_z_m], source="scan")
            tried.append(fix.point_base_m[:2])
            est, iterations, errors = self.second_level(fix)
            if est is not None and not self._trusted(est):
                again, looks = self.look_again(est)
                iterations += looks
                est = est if again is None else again  # no better view: the servo's own, if pickable, is tried
            if est is not None and self._pickable(est):
                return self._pick(fix, est, iterations, relocations, t_first, errors)
            # No part in the wrist view (or it leans too steeply, or lies flat on the floor like a stain):
            # retract, mask the spot, restart.
            relocations += 1
            self._suppress(fix.point_base_m if est is None else est.point_base_m)
            self._retract()
        return CycleResult(False, False,
                           "not_in_view: the wrist pair saw no flat-enough part at the first level's fixes",
                           0, relocations, fix, None, t_first, ())

    def scan_points(self) -> list[np.ndarray]:
        """Centres of a 2 × 2 grid over the bin: where the wrist pair looks when the CFN cannot help."""
        box = self._bin_box()
        if box is None:
            return []
        lo, hi = np.asarray(box.lo[:2]), np.asarray(box.hi[:2])
        return [lo + (hi - lo) * np.array(f) for f in ((0.25, 0.25), (0.75, 0.25), (0.75, 0.75), (0.25, 0.75))]

    def first_level(self) -> OverheadFix | None:
        """The overhead fix once it has been motionless for the configured window, or None on timeout."""
        cfg = self.cfg
        self.cell.home()  # the arm out of the overhead camera's view
        track: list[tuple[float, np.ndarray]] = []
        fix = None
        t_end = self.cell.time_s() + cfg.still_timeout_s
        while self.cell.time_s() <= t_end:
            fix = self.locate_once(self.cell.capture("overhead"))
            if fix is not None:
                track.append((fix.stamp_s, fix.point_base_m[:2]))
                if is_motionless(track, cfg.still_window_s, cfg.still_tol_m):
                    return fix
            self.cell.wait(cfg.still_period_s)
        return None

    def locate_once(self, frame: Frame) -> OverheadFix | None:
        """The first level on one overhead capture: the CFN's fix, refined, inside the bin."""
        suppressed = [s for s, _ in self._suppressed]
        if suppressed and self.background is not None:
            frame = dataclasses.replace(frame, rgb=suppress_regions(frame, suppressed, self.background))
        fix = locate_on_plane(frame, self.locate, self.cfg.plane_z_m)
        if fix is None:
            return None
        fix = self._inside_bin(fix)
        box = self._bin_box()
        if self.cfg.refine.enabled and self.part_look is not None and box is not None:
            found = refine_on_overhead(frame, fix.point_base_m, self.segment, self.cfg.plane_z_m,
                                       np.asarray(box.lo[:2]), np.asarray(box.hi[:2]), self.part_look, self.cfg.refine,
                                       self.cfg.look)
            if found is not None:
                fix = dataclasses.replace(fix, point_base_m=found.point_base_m, pixel=found.pixel, source="cfn+refine",
                                          cfn_point_base_m=fix.point_base_m)
        return fix

    def second_level(self, fix: OverheadFix) -> tuple[StereoEstimate | None, int, tuple[float, ...]]:
        """Servo over the part until centred; (estimate, iterations, lateral errors)."""
        cfg = self.cfg
        target = np.r_[fix.point_base_m[:2], cfg.plane_z_m]
        errors: list[float] = []
        est = None
        for iteration in range(1, cfg.max_iterations + 1):
            if not self.move_above(target):
                return est, iteration - 1, tuple(errors)
            est = self._stereo()
            if est is None:
                return None, iteration, tuple(errors)
            tool_xy = self.cell.tool_pose()[:2, 3]
            errors.append(float(np.linalg.norm(est.point_base_m[:2] - tool_xy)))
            if errors[-1] <= cfg.servo_tol_m:
                return est, iteration, tuple(errors)
            target = est.point_base_m.copy()
        return est, cfg.max_iterations, tuple(errors)

    def look_again(self, est: StereoEstimate) -> tuple[StereoEstimate | None, int]:
        """A trusted estimate of the same part from views shifted ``second_look_m`` along, then across, the
        stereo baseline (None when no view gives one), and how many views were taken."""
        shift = self.cfg.second_look_m
        if shift <= 0:
            return None, 0
        R_base_tool = self.cell.tool_pose()[:3, :3]
        looks = 0
        for direction in (R_base_tool[:, 0], -R_base_tool[:, 0], R_base_tool[:, 1], -R_base_tool[:, 1]):
            if not self.move_above(est.point_base_m + shift * np.r_[direction[:2], 0.0]):
                continue
            looks += 1
            again = self._stereo(expected_base_m=est.point_base_m)
            if (again is not None and self._trusted(again)
                    and np.linalg.norm(again.point_base_m[:2] - est.point_base_m[:2]) < self.cfg.repeat_radius_m):
                return again, looks
        return None, looks

    # --------------------------------------------------------------- helpers
    def _pickable(self, est: StereoEstimate) -> bool:
        """Flat enough for the cup, and standing above the floor as a part does."""
        low = self.cfg.min_part_z_m is not None and est.point_base_m[2] < self.cfg.min_part_z_m
        return not low and tilt_deg(est) <= self.cfg.max_tilt_deg

    def _trusted(self, est: StereoEstimate) -> bool:
        """Pickable, and its fitted plane where its centroids meet (the pair's two depths agree)."""
        return self._pickable(est) and abs(est.plane_offset_m) <= self.cfg.max_plane_offset_m

    def _bin_box(self):
        """The bin's interior (the workspace zone named ``bin``), or None if the cell has none."""
        return next((box for name, box in self.cell.workspace.low_zones if name == "bin"), None)

    def _inside_bin(self, fix: OverheadFix) -> OverheadFix:
        """The fix moved to the nearest point inside the bin: parts lie nowhere else."""
        box = self._bin_box()
        if box is None:
            return fix
        xy = np.clip(fix.point_base_m[:2], np.asarray(box.lo[:2]), np.asarray(box.hi[:2]))
        return fix if np.allclose(xy, fix.point_base_m[:2]) else dataclasses.replace(
            fix, point_base_m=np.r_[xy, fix.point_base_m[2]])

    def _stereo(self, expected_base_m: np.ndarray | None = None) -> StereoEstimate | None:
        """The wrist pair's estimate of the part nearest ``expected_base_m`` (default: on the tool axis at the
        standard height)."""
        left, right = self.cell.capture("wrist_left"), self.cell.capture("wrist_right")
        expected = (self.cell.tool_pose()[:3, 3] - np.array([0.0, 0.0, self.cfg.standard_height_m])
                    if expected_base_m is None else np.asarray(expected_base_m, float))
        return locate_in_pair(left, right, self.segment(left.rgb), self.segment(right.rgb), expected,
                              self.cfg.stereo, self.part_look, self.cfg.look, [d for d, _ in self._suppressed])

    def move_above(self, point: np.ndarray) -> bool:
        """Tool straight down at the standard height over ``point``; False when unreachable."""
        T = make_T(R_TOOL_DOWN, np.r_[point[:2], point[2] + self.cfg.standard_height_m])
        T_ok = self.cell.reachable_tool_pose(T, yaw_search=True)
        if T_ok is None:
            return False
        try:
            self.cell.move_tool(T_ok, self.cfg.move_speed_m_s)
        except CellError:
            return False
        self.cell.wait(self.cfg.settle_s)
        return True

    def _pick(self, fix: OverheadFix, est: StereoEstimate, iterations: int, relocations: int, t_first: float,
              errors: tuple[float, ...]) -> CycleResult:
        plan = plan_suction_pick(self.cell, est.point_base_m, est.normal_base, self.cfg.pick)
        if plan is None:
            self._suppress(est.point_base_m)
            return CycleResult(True, False, "no_reachable_pose: no collision-free approach to the estimate",
                               iterations, relocations, fix, est, t_first, errors)
        outcome = execute_suction_pick(self.cell, plan, self.cfg.pick)
        if not outcome.success:
            self._suppress(est.point_base_m)
        return CycleResult(True, outcome.success, outcome.reason, iterations, relocations, fix, est, t_first,
                           errors)

    def _suppress(self, point_base_m: np.ndarray) -> None:
        self._suppressed.append((Suppressed(np.asarray(point_base_m, float).copy(), self.cfg.suppress_radius_m),
                                 self.cfg.suppress_cycles))

    def _age_suppressed(self) -> None:
        self._suppressed = [(s, n - 1) for s, n in self._suppressed if n > 1]

    def _retract(self) -> None:
        try:
            lift_to_transit(self.cell, self.cfg.pick)
        except CellError:
            self.cell.home()


def tilt_deg(est: StereoEstimate) -> float:
    """The estimated surface normal's angle from vertical, degrees."""
    return float(np.degrees(np.arccos(np.clip(est.normal_base[2], -1.0, 1.0))))


def run_cycles(controller: TwoLevelController, bin_empty: Callable[[], bool], max_attempts: int = 200,
               max_idle_cycles: int = 3, on_cycle: Callable[[CycleResult], None] | None = None) -> list[CycleResult]:
    """Cycle until ``bin_empty()``, ``max_attempts`` picks were tried, or ``max_idle_cycles`` cycles in a
    row found nothing or failed."""
    results: list[CycleResult] = []
    idle = 0
    while not bin_empty() and sum(r.attempted for r in results) < max_attempts and idle < max_idle_cycles:
        r = controller.cycle()
        results.append(r)
        idle = 0 if r.success else idle + 1
        if on_cycle:
            on_cycle(r)
    try:
        controller.cell.home()
    except CellError as e:  # the run's results stand; the next run starts by homing again
        log.warning("could not move the arm home after the run: %s", e)
    return results
