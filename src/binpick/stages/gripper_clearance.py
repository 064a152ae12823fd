"""A refine stage: the suction tool swept along the planned approach and retreat, against the scene's depth.

The seal's clearance test looks along the site's normal only; the pick then comes down along the normal
from a stand-off and lifts straight up, with the rod and the wrist cameras' bar behind the cup. Here the
pick is planned as the execute stage will plan it, the tool's capsules
(:mod:`binpick.perception.gripper_sweep`) are swept along the stand-off → grasp and grasp → lift moves,
and a candidate whose tool would run into what the camera saw (a tall neighbour, a wall's top) is
rejected with the part of the tool that hits. The part being picked is left out (it goes up with the
cup); the walls themselves are the workspace limits' business.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from binpick.control.suction_pick import SuctionPickConfig, plan_suction_pick, pointing_down_above
from binpick.perception.gripper_sweep import Capsule, sweep_poses, swept_hits
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Rejection, StageContext
from binpick.stages.depth_suction import SCENE_KEY, SCENE_LABELS_KEY

__all__ = ["GripperClearance"]


@dataclass(frozen=True, eq=False)
class GripperClearance:
    """Refine stage: reject a suction candidate whose swept tool hits the scene's depth.

    Attributes:
        tool: the tool's capsules.
        pick: the pick's settings (the stand-off and the transit height the plan uses).
        min_points: this many hit points make a collision (fewer are noise).
    """

    tool: Sequence[Capsule]
    pick: SuctionPickConfig
    min_points: int = 3
    name: str = "gripper_clearance"
    moves_robot: ClassVar[bool] = False  # it plans, never moves: a service may leave it to the robot program

    def refine(self, candidate: Candidate, ctx: StageContext) -> Candidate | Rejection:
        scene = candidate.extras.get(SCENE_KEY)
        if scene is None:  # a perceive stage that keeps no scene: nothing to check against
            return candidate
        labels, own = candidate.extras.get(SCENE_LABELS_KEY), candidate.extras.get("segment")
        if labels is not None and own is not None:
            scene = np.asarray(scene)[np.asarray(labels) != own]
        plan = plan_suction_pick(ctx.need_cell(self.name), candidate.point_base_m, candidate.normal_base, self.pick)
        if plan is None:  # the execute stage will say why
            return candidate
        lift = pointing_down_above(plan.T_grasp, self.pick.transit_z_m)
        lift[:3, :3] = plan.T_grasp[:3, :3]  # the tool turns upright on the way; judged in its grasp attitude
        poses = sweep_poses([plan.T_pre, plan.T_grasp]) + sweep_poses([plan.T_grasp, lift])
        hits = {k: n for k, n in swept_hits(np.asarray(scene), poses, self.tool).items() if n >= self.min_points}
        if hits:
            what = ", ".join(f"the {k} ({n} points)" for k, n in sorted(hits.items()))
            return Rejection(self.name, f"gripper_collision: {what} would run into the scene along the approach or "
                                        "the retreat", candidate)
        return candidate.but(candidate.stage, extras={"swept_clear": True})
