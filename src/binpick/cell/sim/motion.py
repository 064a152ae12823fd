"""Arm motion in the simulated cell: Cartesian moves through IK to joint servos.

A move is planned completely before the arm stirs: a straight-line tool path
with a trapezoidal profile (speed and acceleration limits), the workspace
check along the whole path, and an IK solution per control period seeded
from the previous one. Only then are the joint servo targets streamed,
interpolated per physics step, and the arm allowed to settle.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.ik import ArmIK
from binpick.cell.sim.model_index import ModelIndex
from binpick.cell.workspace import WorkspaceLimits, segment_points
from binpick.errors import UnreachableError
from binpick.geometry.trajectory import cartesian_path
from binpick.geometry.transforms import R_TOOL_DOWN, rotation_about_axis

# A joint configuration with the tool pointing down, like UR's own home.
Q_REFERENCE = np.array([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
HOME_POSITION_M = np.array([0.15, 0.36, 0.50])
BIN_SEED_HEIGHT_M = 0.35
MAX_JOINT_STEP_RAD = 0.35  # per control period: larger jumps mean a flip through a singularity
IK_TOL_M, IK_TOL_RAD = 1e-3, 5e-3  # waypoints along a path
FINAL_TOL_M, FINAL_TOL_RAD = 5e-5, 3e-4
CONTACT_TOLERANCE_M = 0.001


def yaw_candidates(search: bool, step_deg: float = 30.0) -> list[float]:
    """0, +30°, −30°, +60°, … up to 180°: nearest first."""
    if not search:
        return [0.0]
    out = [0.0]
    k = 1
    while k * step_deg <= 180.0:
        out += [np.radians(k * step_deg), -np.radians(k * step_deg)]
        k += 1
    return out[:-1] if abs(out[-1]) == np.pi else out


class ArmMotion:
    """Plans and executes tool moves for one compiled cell (stateful: commanded pose)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        index: ModelIndex,
        ik: ArmIK,
        config: SimCellConfig,
        tick: Callable[[], None],
        on_move_start: Callable[[float], None] | None = None,
    ) -> None:
        self.model, self.data, self.index, self.ik, self.cfg = model, data, index, ik, config
        self.tick = tick
        self.on_move_start = on_move_start or (lambda _duration: None)
        self.steps_per_tick = max(1, round(config.control_dt_s / model.opt.timestep))
        bin_xy = config.bin.center_xy_m
        self.q_bin = self._solve_chain([np.r_[bin_xy, BIN_SEED_HEIGHT_M]], Q_REFERENCE)
        self.q_home = self._solve_chain([np.r_[bin_xy, 0.5], HOME_POSITION_M], self.q_bin)
        self.T_home = ik.forward(self.q_home)
        self.q_cmd = self.q_home.copy()
        self.T_cmd = self.T_home.copy()
        self._scratch = mujoco.MjData(model)

    def _solve_chain(self, positions: list[np.ndarray], q_seed: np.ndarray) -> np.ndarray:
        q = q_seed
        for p in positions:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R_TOOL_DOWN, p
            for _ in range(10):  # a far target: walk there in a few solves
                r = self.ik.solve(T, q)
                q = r.q
                if r.converged(FINAL_TOL_M, FINAL_TOL_RAD):
                    break
        return q

    # --------------------------------------------------------------- state
    def teleport_home(self) -> None:
        self.data.qpos[self.index.arm_qpos] = self.q_home
        self.data.qvel[self.index.arm_dof] = 0.0
        self.data.ctrl[self.index.arm_actuators] = self.q_home
        self.q_cmd, self.T_cmd = self.q_home.copy(), self.T_home.copy()
        mujoco.mj_forward(self.model, self.data)

    def measured_tool_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self.index.tcp_site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.index.tcp_site]
        return T

    # ----------------------------------------------------------- execution
    def _advance(self, q_from: np.ndarray, q_to: np.ndarray) -> None:
        """One control period: servo targets ramp from q_from to q_to over the physics steps."""
        n = self.steps_per_tick
        for s in range(1, n + 1):
            self.data.ctrl[self.index.arm_actuators] = q_from + (q_to - q_from) * (s / n)
            mujoco.mj_step(self.model, self.data)
        self.tick()

    def hold(self, done: Callable[[], bool], max_s: float) -> None:
        """Keep the commanded pose for up to ``max_s`` seconds or until ``done()``."""
        for _ in range(max(1, int(np.ceil(max_s / self.cfg.control_dt_s)))):
            self._advance(self.q_cmd, self.q_cmd)
            if done():
                return

    def move_linear(
        self,
        T_goal: np.ndarray,
        speed_m_s: float | None,
        check_path: Callable[[np.ndarray], None],
        stop: Callable[[], bool] | None = None,
    ) -> bool:
        """Execute a planned straight move; with ``stop``, halt where it first returns True.

        Returns True when the move was halted by ``stop``.
        """
        lim = self.cfg.motion
        v = min(speed_m_s or lim.default_speed_m_s, lim.max_speed_m_s)
        if v <= 0:
            raise ValueError(f"speed_m_s must be positive, got {speed_m_s}")
        times, poses = cartesian_path(self.T_cmd, T_goal, v, lim.max_accel_m_s2, lim.max_angular_speed_rad_s,
                                      lim.max_angular_accel_rad_s2, self.cfg.control_dt_s)
        check_path(segment_points(self.T_cmd[:3, 3], T_goal[:3, 3]))
        qs = self._joint_path(poses)
        self.on_move_start(float(times[-1]))
        for k in range(1, len(qs)):
            self._advance(qs[k - 1], qs[k])
            if stop is not None and stop():
                # Hold where the arm is, not where the command had got to: the servo
                # lags the command, and driving on through the lag would press on.
                self.q_cmd = self.data.qpos[self.index.arm_qpos].copy()
                self.T_cmd = self.ik.forward(self.q_cmd)
                self.hold(self._on_target, lim.settle_timeout_s)
                return True
        self.q_cmd, self.T_cmd = qs[-1], T_goal.copy()
        self.hold(self._on_target, lim.settle_timeout_s)
        return False

    def _on_target(self) -> bool:
        err = np.linalg.norm(self.data.site_xpos[self.index.tcp_site] - self.T_cmd[:3, 3])
        speed = np.abs(self.data.qvel[self.index.arm_dof]).max()
        return err < self.cfg.motion.settle_tolerance_m and speed < 0.02

    def _joint_path(self, poses: np.ndarray) -> list[np.ndarray]:
        qs = [self.q_cmd.copy()]
        for k in range(1, len(poses)):
            last = k == len(poses) - 1
            tol = (FINAL_TOL_M, FINAL_TOL_RAD) if last else (IK_TOL_M, IK_TOL_RAD)
            r = self.ik.solve(poses[k], qs[-1], *tol)
            if not r.converged(*tol):  # slow convergence near a limit: give it more iterations
                r = self.ik.solve(poses[k], r.q, *tol)
            if not r.converged(*tol):
                raise UnreachableError(
                    f"no IK solution at {np.round(poses[k][:3, 3], 3)} m (residual {r.position_error_m * 1e3:.1f} mm); "
                    "the pose is out of the arm's reach"
                )
            if np.abs(r.q - qs[-1]).max() > MAX_JOINT_STEP_RAD:
                raise UnreachableError(f"the path passes a singularity near {np.round(poses[k][:3, 3], 3)} m")
            qs.append(r.q)
        return qs

    def move_home(self, check_path: Callable[[np.ndarray], None]) -> None:
        """Up to the safe height, then home: a straight move where the arm can follow one, else a joint
        move (a robot's "movej"): from a tilted pose the straight path to home can leave the arm's reach."""
        low_z = self._safe_height()
        T = self.T_cmd.copy()
        if T[2, 3] < low_z:
            T[2, 3] = low_z + 0.02
            self.move_linear(T, None, check_path)
        try:
            self.move_linear(self.T_home, None, check_path)
        except UnreachableError:
            self.move_joints(self.q_home, check_path)

    def move_joints(self, q_goal: np.ndarray, check_path: Callable[[np.ndarray], None],
                    max_joint_speed_rad_s: float = 1.0) -> None:
        """Interpolate the joints linearly to ``q_goal`` at most ``max_joint_speed_rad_s``; the tool
        centre's path (forward kinematics of the samples) is checked against the workspace first."""
        q0 = self.q_cmd.copy()
        q_goal = np.asarray(q_goal, float)
        n = max(2, int(np.ceil(np.abs(q_goal - q0).max() / (max_joint_speed_rad_s * self.cfg.control_dt_s))))
        qs = [q0 + (q_goal - q0) * (k / n) for k in range(n + 1)]
        check_path(np.array([self.ik.forward(q)[:3, 3] for q in qs[::max(1, n // 60)] + [q_goal]]))
        for k in range(1, len(qs)):
            self._advance(qs[k - 1], qs[k])
        self.q_cmd, self.T_cmd = q_goal.copy(), self.ik.forward(q_goal)
        self.hold(self._on_target, self.cfg.motion.settle_timeout_s)

    def _safe_height(self) -> float:
        return self.cfg.bin.wall_height_m + 0.05

    # ------------------------------------------------------------ planning
    def reachable_pose(self, T: np.ndarray, yaw_search: bool, workspace: WorkspaceLimits) -> np.ndarray | None:
        """First yaw variant of T that IK reaches without the robot touching anything but with its cup
        (or fingers). Suction: any of ``yaw_candidates``; jaw: T or T turned by a half turn."""
        if workspace.violation(T[:3, 3][None]):
            return None
        # A jaw turned about its axis grasps differently; only a half turn grasps the same way.
        if self.cfg.tool.kind == "suction":
            yaws = yaw_candidates(yaw_search)
        else:
            yaws = [0.0, np.pi] if yaw_search else [0.0]
        for yaw in yaws:
            Ty = T.copy()
            Ty[:3, :3] = T[:3, :3] @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), yaw)
            r = self.ik.solve(Ty, self.q_bin, FINAL_TOL_M, FINAL_TOL_RAD)
            if not r.converged(FINAL_TOL_M, FINAL_TOL_RAD):
                r = self.ik.solve(Ty, r.q, FINAL_TOL_M, FINAL_TOL_RAD)
                if not r.converged(FINAL_TOL_M, FINAL_TOL_RAD):
                    continue
            if self.collision_free(r.q):
                return Ty
        return None

    def collision_free(self, q: np.ndarray) -> bool:
        """Whether the arm at q touches nothing with any geom other than its suction cup or fingers."""
        s = self._scratch
        s.qpos[:] = self.data.qpos
        s.qpos[self.index.arm_qpos] = q
        mujoco.mj_fwdPosition(self.model, s)
        robot, tool = self.index.robot_bodies, self.index.tool_contact_bodies
        body = self.model.geom_bodyid
        for c in s.contact[: s.ncon]:
            b1, b2 = int(body[c.geom1]), int(body[c.geom2])
            if (b1 in robot) == (b2 in robot) or b1 in tool or b2 in tool:
                continue
            if c.dist < -CONTACT_TOLERANCE_M:
                return False
        return True
