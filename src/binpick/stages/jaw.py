"""The execute stage of every jaw recipe: plan and run the shared parallel-jaw grasp."""

from __future__ import annotations

from dataclasses import dataclass

from binpick.control.jaw_grasp import (
    JawGrasp,
    JawGraspConfig,
    execute_jaw_grasp,
    plan_jaw_grasp,
)
from binpick.control.suction_pick import PickOutcome
from binpick.errors import CellError, ConfigError
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext

__all__ = ["JawPick"]


@dataclass(frozen=True, eq=False)
class JawPick:
    """Descend along the candidate's approach with the jaws open, close along its closing axis, lift, check
    the grip, carry to the tray; the arm goes home after every grasp (out of the overhead camera's view).

    A candidate already planned by :class:`~binpick.stages.grasp_instances.ReachableGrasp` carries its plan
    (``extras["jaw_grasp"]``); else the grasp is planned here (the floor height bounds the finger tips; the
    jaws open to the candidate's ``extras["opening_m"]`` when it says one, else fully)."""

    cfg: JawGraspConfig
    floor_z_m: float
    name: str = "jaw_pick"

    def plan(self, candidate: Candidate, ctx: StageContext) -> JawGrasp | None:
        planned = candidate.extras.get("jaw_grasp")
        if isinstance(planned, JawGrasp):
            return planned
        if candidate.closing_base is None:
            raise ConfigError(f"stage {self.name} needs a candidate with a closing axis (a jaw grasp); stage "
                              f"{candidate.stage!r} gave none")
        opening = candidate.extras.get("opening_m")
        return plan_jaw_grasp(ctx.need_cell(self.name), candidate.point_base_m, candidate.approach_base,
                              candidate.closing_base, self.floor_z_m, self.cfg,
                              None if opening is None else float(opening))

    def execute(self, candidate: Candidate, plan: object, ctx: StageContext) -> PickOutcome:
        cell = ctx.need_cell(self.name)
        outcome = execute_jaw_grasp(cell, plan, self.cfg)  # type: ignore[arg-type]
        try:
            cell.home()
        except CellError:
            pass
        return outcome
