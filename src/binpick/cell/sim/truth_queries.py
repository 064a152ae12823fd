"""The simulated cell's ground truth (:class:`binpick.cell.truth.GroundTruthSource`), mixed into SimCell.

What the oracle and the benchmarks may read and a recipe must not: every part's
pose and status, suction candidates with their clearance, the held part, the
hidden fraction of each part seen from above, noise-free renders with instance
ids, the wrist cameras' true poses on the tool, and the safety counters. The
values are the simulator-free types of :mod:`binpick.cell.truth`; the
computations are :mod:`binpick.cell.sim.ground_truth`'s.

Frames and units: world (= base) frame, metres; ``(4, 4)`` homogeneous poses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from binpick.cell.sim import ground_truth
from binpick.cell.truth import GraspCandidate, PartState, Visibility
from binpick.geometry.transforms import invert_T

if TYPE_CHECKING:
    from binpick.cell.sim.config import ToolGeometry
    from binpick.cell.sim.jaw_gripper import JawGripper
    from binpick.cell.sim.model_index import ModelIndex
    from binpick.cell.sim.motion import ArmMotion
    from binpick.cell.sim.parts import PartGeometry
    from binpick.cell.sim.render import CameraRig, CameraSetup
    from binpick.cell.sim.suction_cup import SuctionCup

__all__ = ["FOOTPRINT_MARGIN_M", "GroundTruthQueries"]

#: The footprint a suction candidate is checked over: the cup plus this much (a lip that only just fits
#: leaks as soon as the part shifts under it), metres.
FOOTPRINT_MARGIN_M = 0.002


class GroundTruthQueries:
    """Ground-truth queries of :class:`~binpick.cell.sim.cell.SimCell`, read from its model and data.

    The host provides the attributes below and ``_setup(camera)`` (the camera's setup, UnknownNameError
    for an unknown name) and ``_live_parts()`` (the ids of the parts in the bin).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    index: ModelIndex
    rig: CameraRig
    motion: ArmMotion
    tool: ToolGeometry
    part_types: dict[str, PartGeometry]
    part_kind: dict[int, str]
    status: dict[int, str]
    cup: SuctionCup | None
    jaw: JawGripper | None
    workspace_violations: int
    refused_moves: int

    if TYPE_CHECKING:  # the host's
        def _setup(self, camera: str) -> CameraSetup: ...
        def _live_parts(self) -> list[int]: ...

    def part_states(self) -> tuple[PartState, ...]:
        return tuple(
            PartState(pid, self.part_kind[pid], ground_truth.part_pose(self.data, self.index, pid), self.status[pid])
            for pid in self.index.part_ids
        )

    def grasp_candidates(self) -> tuple[GraspCandidate, ...]:
        """Suction sites (the cup's footprint checked), whatever the tool: no jaw grasps yet."""
        geo = {pid: self.part_types[self.part_kind[pid]] for pid in self.index.part_ids}
        held = self.held_part()
        live = [p for p in self._live_parts() if p != held]
        footprint = self.tool.cup_radius_m + FOOTPRINT_MARGIN_M
        return ground_truth.grasp_candidates(self.model, self.data, self.index, geo, live, footprint)

    def held_part(self) -> int | None:
        """Ground truth: the part held by the vacuum, or squeezed by both jaws (the grip check)."""
        return self.cup.held if self.cup is not None else self.jaw.held_part()

    def part_surface_points(self, part_id: int) -> np.ndarray:
        """``(N, 3)`` the part's mesh vertices in the world frame, metres."""
        T = ground_truth.part_pose(self.data, self.index, part_id)
        return self.part_types[self.part_kind[part_id]].visual_vertices @ T[:3, :3].T + T[:3, 3]

    def covered_fractions(self) -> dict[int, float]:
        vis, _ = self.visibility("overhead")
        return {pid: 1.0 - v.visible_fraction if v.unoccluded_px else 1.0 for pid, v in vis.items()}

    def safety_counters(self) -> dict[str, int]:
        """Measured tool excursions outside the limits, and moves the limits refused."""
        return {"workspace_violations": self.workspace_violations, "refused_moves": self.refused_moves}

    def visibility(self, camera: str) -> tuple[dict[int, Visibility], np.ndarray]:
        self._setup(camera)
        mujoco.mj_forward(self.model, self.data)
        return ground_truth.visibility(self.model, self.data, self.index, self.rig, camera, self._live_parts())

    def render_truth(self, camera: str) -> dict[str, np.ndarray]:
        """Noise- and fault-free RGB, depth (m) and instance ids of one camera, all lined up with the RGB
        (also for a camera with a separate depth sensor, whose own image ``capture`` gives)."""
        self._setup(camera)
        mujoco.mj_forward(self.model, self.data)
        return {
            "rgb": self.rig.rgb(self.data, camera),
            "depth_m": self.rig.depth_m(self.data, camera),
            "instances": self.rig.instances(self.data, camera),
        }

    def T_tool_camera(self, camera: str) -> np.ndarray:
        """Ground truth of an eye-in-hand camera's pose on the tool (what hand-eye calibration recovers)."""
        mujoco.mj_forward(self.model, self.data)
        return invert_T(self.motion.measured_tool_pose()) @ self.rig.T_world_camera(self.data, camera)

    def parts_in_bin(self) -> list[int]:
        return [p for p in self.index.part_ids if self.status[p] == "in_bin"]
