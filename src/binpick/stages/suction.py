"""The execute stage of every suction recipe: plan and run the shared suction pick."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from typing import Literal

from binpick.control.suction_pick import (
    PickOutcome,
    PickPlan,
    SuctionPickConfig,
    execute_suction_pick,
    lift_to_transit,
    plan_suction_pick,
)
from binpick.errors import CellError
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext

__all__ = ["SuctionPick", "sort_place_xy"]

log = logging.getLogger(__name__)


def sort_place_xy(place_xy_m: tuple[float, float], slot: int, n_slots: int,
                  spacing_m: float) -> tuple[float, float]:
    """Where slot ``slot`` (1..n) of ``n_slots`` lies: slots ``spacing_m`` apart along x, centred on ``place_xy_m``."""
    offset = (slot - (n_slots + 1) / 2) * spacing_m
    return (place_xy_m[0] + offset, place_xy_m[1])


@dataclass(frozen=True, eq=False)
class SuctionPick:
    """Suction along the candidate's approach: stand-off, guarded descent until sealed, lift, tray.

    Attributes:
        cfg: the pick's heights, speeds and the tray point.
        sort_classes: class names in tray-slot order; a candidate of one of them is put in its slot
            (``sort_spacing_m`` apart, seed 002 sorts by class). None: everything to ``cfg.place_xy_m``.
        after_failure: what the arm does after a failed pick: ``"none"``, ``"lift"`` (up to the transit
            height) or ``"home"`` (lift, then home: out of a fixed camera's view).
    """

    cfg: SuctionPickConfig
    sort_classes: tuple[str, ...] | None = None
    sort_spacing_m: float = 0.15
    after_failure: Literal["none", "lift", "home"] = "none"
    name: str = "suction_pick"

    def plan(self, candidate: Candidate, ctx: StageContext) -> PickPlan | None:
        return plan_suction_pick(ctx.need_cell(self.name), candidate.point_base_m, candidate.normal_base, self.cfg)

    def execute(self, candidate: Candidate, plan: object, ctx: StageContext) -> PickOutcome:
        cell = ctx.need_cell(self.name)
        outcome = execute_suction_pick(cell, plan, self._for(candidate))  # type: ignore[arg-type]
        if not outcome.success and self.after_failure != "none":
            try:
                lift_to_transit(cell, self.cfg)
                if self.after_failure == "home":
                    cell.home()
            except CellError as e:
                log.warning("could not clear the arm away after a failed pick (%s)", e)
        return outcome

    def _for(self, candidate: Candidate) -> SuctionPickConfig:
        if not self.sort_classes or candidate.class_name not in self.sort_classes:
            return self.cfg
        slot = self.sort_classes.index(candidate.class_name) + 1
        place = sort_place_xy(self.cfg.place_xy_m, slot, len(self.sort_classes), self.sort_spacing_m)
        return dataclasses.replace(self.cfg, place_xy_m=place)
