"""Seed 000's first level as a sense stage: the overhead fix, motionless, on the working plane.

The CFN locates one part on the overhead image; the fine step moves its answer
to the nearest part-like silhouette the wrist segmenter finds on windows tiled
over the bin (:mod:`binpick.perception.overhead_refine`); the fix is taken once
it has held still for a second (§3). Spots the pick loop remembers as failed are
painted over with the empty-bin background before the CFN looks (it then answers
with another part), and a fix that lands where this cycle already looked is
replaced by the next point of a 2 × 2 scan over the bin.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator, Sequence

import numpy as np

from binpick.cell.interface import Frame
from binpick.cell.workspace import Box
from binpick.control.two_level import TwoLevelConfig, scan_points
from binpick.errors import ConfigError
from binpick.perception.networks import Locate, Segment
from binpick.perception.overhead_locate import (
    OverheadFix,
    Suppressed,
    locate_on_plane,
    suppress_regions,
)
from binpick.perception.overhead_refine import refine_on_overhead
from binpick.perception.part_look import PartLook
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Perception, StageContext
from binpick.stages.looks import CameraLook, StillConfig, until_still

__all__ = ["FirstLevel", "suppressed_discs"]


def suppressed_discs(ctx: StageContext) -> list[Suppressed]:
    """The loop's remembered failures as discs of its avoid radius (what seed 000 masks and skips)."""
    return [Suppressed(s.point_base_m, ctx.avoid.cfg.radius_m) for s in ctx.avoid.spots]


class FirstLevel:
    """The sense stage of seed 000 (one candidate per look: the CFN has one output).

    Args:
        locate: the CFN (overhead RGB → (m, n)).
        segment: the wrist segmenter (RGB → part probability), for the fine step.
        cfg: the two-level settings (``plane_z_m`` must be set).
        bin_box: the bin's interior (the workspace's ``bin`` zone): fixes are clamped into it and the
            fine step tiles it; None: no clamp, no fine step, no scan.
        background: the empty-bin overhead photo (RGB), to paint failed spots over; None: no painting.
        part_look: the part's size, colour and outline; None: the CFN alone.
    """

    name = "first_level"

    def __init__(self, locate: Locate, segment: Segment, cfg: TwoLevelConfig, bin_box: Box | None,
                 background: np.ndarray | None = None, part_look: PartLook | None = None) -> None:
        if cfg.plane_z_m is None:
            raise ConfigError("the first level needs its working plane: set the controller's plane_z_m (metres "
                              "above the robot base), or build the recipe's stages from its photos "
                              "(binpick.recipes.two_level.build_stages reads it there)")
        self.locate, self.segment, self.cfg, self.bin_box = locate, segment, cfg, bin_box
        self.background, self.part_look = background, part_look
        self.still = StillConfig(cfg.still_window_s, cfg.still_tol_m, cfg.still_period_s, cfg.still_timeout_s)
        self._tried: list[np.ndarray] = []
        self._scan: Iterator[np.ndarray] = iter(())

    def begin_cycle(self) -> None:
        self._tried = []
        self._scan = iter(scan_points(self.bin_box))

    def still_fix(self, ctx: StageContext) -> tuple[tuple[Frame, ...], OverheadFix | None]:
        """Home, then the overhead fix once it has been motionless for the configured window (None on
        timeout), and the last frames looked at."""
        frames, found = until_still(ctx, CameraLook(("overhead",)), lambda fr: self._fix(fr, ctx), self.still)
        return frames, None if found is None else found.extras["fix"]  # type: ignore[return-value]

    def sense(self, ctx: StageContext) -> Perception:
        t0 = time.perf_counter()
        frames, fix = self.still_fix(ctx)
        ctx.add(self.name, "first_level_s", time.perf_counter() - t0)
        ctx.add(self.name, "looks", 1)
        if fix is None:
            return Perception(frames, [])
        if any(np.linalg.norm(fix.point_base_m[:2] - t) < self.cfg.repeat_radius_m for t in self._tried):
            # The CFN's single output keeps landing where the pair saw nothing (between parts, off the
            # bin): look with the pair itself, over the bin in turn.
            xy = next(self._scan, None)
            if xy is None:
                return Perception(frames, [])
            fix = dataclasses.replace(fix, point_base_m=np.r_[xy, self.cfg.plane_z_m], source="scan")
        self._tried.append(fix.point_base_m[:2])
        return Perception(frames, [self._candidate(fix)])

    def _fix(self, frames: Sequence[Frame], ctx: StageContext) -> Candidate | None:
        fix = self.locate_once(frames[0], suppressed_discs(ctx))
        return None if fix is None else self._candidate(fix)

    def _candidate(self, fix: OverheadFix) -> Candidate:
        return Candidate.suction(fix.point_base_m, None, self.name, camera="overhead", extras={"fix": fix})

    def locate_once(self, frame: Frame, suppressed: Sequence[Suppressed] = ()) -> OverheadFix | None:
        """The first level on one overhead capture: the CFN's fix, refined, inside the bin."""
        cfg = self.cfg
        if suppressed and self.background is not None:
            frame = dataclasses.replace(frame, rgb=suppress_regions(frame, suppressed, self.background))
        fix = locate_on_plane(frame, self.locate, cfg.plane_z_m)
        if fix is None:
            return None
        box = self.bin_box
        if box is None:
            return fix
        lo, hi = np.asarray(box.lo[:2]), np.asarray(box.hi[:2])
        xy = np.clip(fix.point_base_m[:2], lo, hi)
        if not np.allclose(xy, fix.point_base_m[:2]):
            fix = dataclasses.replace(fix, point_base_m=np.r_[xy, fix.point_base_m[2]])
        if cfg.refine.enabled and self.part_look is not None:
            found = refine_on_overhead(frame, fix.point_base_m, self.segment, cfg.plane_z_m, lo, hi, self.part_look,
                                       cfg.refine, cfg.look)
            if found is not None:
                fix = dataclasses.replace(fix, point_base_m=found.point_base_m, pixel=found.pixel,
                                          source="cfn+refine", cfn_point_base_m=fix.point_base_m)
        return fix
