"""Inverse kinematics of the cell's arm with mink, on an arm-only MuJoCo model.

The arm-only model has the same kinematic tree as the full cell but no parts,
so the QP has six variables and a solve takes about a millisecond.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from binpick.cell.sim.config import ToolGeometry
from binpick.cell.sim.robot_xml import arm_only_model_xml


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray  # (6,) joint angles, rad
    position_error_m: float
    rotation_error_rad: float
    iterations: int

    def converged(self, tol_m: float, tol_rad: float) -> bool:
        return self.position_error_m <= tol_m and self.rotation_error_rad <= tol_rad


class ArmIK:
    """Solves tool-centre-point poses for the six arm joints (stateful: owns a mink configuration)."""

    def __init__(self, tool: ToolGeometry, max_iterations: int = 60) -> None:
        self.model = mujoco.MjModel.from_xml_string(arm_only_model_xml(tool))
        self.configuration = mink.Configuration(self.model)
        self.task = mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=1.0, lm_damping=0.01)
        self.posture = mink.PostureTask(self.model, cost=1e-3)
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.max_iterations = max_iterations
        self._site = self.model.site("tcp").id
        self._data = mujoco.MjData(self.model)

    def forward(self, q: np.ndarray) -> np.ndarray:
        """``T_base_tool`` (4,4) for joint angles q (6,)."""
        self._data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self._data)
        T = np.eye(4)
        T[:3, :3] = self._data.site_xmat[self._site].reshape(3, 3)
        T[:3, 3] = self._data.site_xpos[self._site]
        return T

    def solve(
        self,
        T_base_tool: np.ndarray,
        q_seed: np.ndarray,
        tol_m: float = 1e-4,
        tol_rad: float = 1e-3,
    ) -> IKResult:
        """Iterate from ``q_seed`` towards the target; the posture task pulls to the seed."""
        self.configuration.update(np.asarray(q_seed, float).copy())
        self.posture.set_target(np.asarray(q_seed, float))
        self.task.set_target(mink.SE3.from_matrix(np.asarray(T_base_tool, float)))
        tasks = [self.task, self.posture]
        pos_err = rot_err = np.inf
        for it in range(1, self.max_iterations + 1):
            vel = mink.solve_ik(self.configuration, tasks, 0.5, "daqp", damping=1e-3, limits=self.limits)
            self.configuration.integrate_inplace(vel, 0.5)
            err = self.task.compute_error(self.configuration)
            pos_err, rot_err = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            if pos_err <= tol_m and rot_err <= tol_rad:
                break
        return IKResult(self.configuration.q.copy(), pos_err, rot_err, it)
