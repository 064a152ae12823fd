"""A Universal Robots arm with a suction cup, driven through a :class:`URTransport` (``ur_rtde``, or the dry
run): linear moves at a speed, the suction valve on a digital output, the vacuum switch on a digital input.

Every motion is checked against the cell's workspace limits along its whole straight path, and against the
controller's safety limits and inverse kinematics, before anything is sent; a refused move sends nothing. A
protective stop during a move raises ProtectiveStopError; :meth:`URRobot.recover` clears it and homes.
Poses are ``T_base_tool`` in the robot's base frame (the cell's base frame), metres; the controller's TCP must
be set to the cup's lip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.hardware.ur_transport import OUTPUT_BANKS, URTransport
from binpick.cell.workspace import WorkspaceLimits, segment_points
from binpick.errors import (CellError, ConfigError, ProtectiveStopError, UnknownNameError, UnreachableError,
                            WorkspaceViolationError)
from binpick.geometry.robot_pose import R_from_rotvec, rotvec_from_R
from binpick.geometry.transforms import rotation_about_axis

__all__ = ["URConfig", "URRobot", "ur_pose_from_T", "T_from_ur_pose"]


def ur_pose_from_T(T_base_tool: np.ndarray) -> np.ndarray:
    """``(4, 4)`` pose → ``(6,)`` ``[x, y, z, rx, ry, rz]`` (metres; axis-angle, radians) as ``ur_rtde`` takes it."""
    T = np.asarray(T_base_tool, float)
    return np.r_[T[:3, 3], rotvec_from_R(T[:3, :3])]


def T_from_ur_pose(pose: np.ndarray) -> np.ndarray:
    """``(6,)`` ``ur_rtde`` pose → ``(4, 4)`` ``T_base_tool``."""
    p = np.asarray(pose, float).reshape(6)
    T = np.eye(4)
    T[:3, :3] = R_from_rotvec(p[3:])
    T[:3, 3] = p[:3]
    return T


@dataclass(frozen=True)
class URConfig:
    """How binpick drives a UR arm (``cell.yaml``'s ``robot`` section; metres, radians, seconds).

    Attributes:
        host: the controller's address.
        speed_m_s, accel_m_s2: default linear move speed and acceleration.
        guard_speed_m_s: the speed of a guarded move until sealed.
        stop_accel_m_s2: the deceleration when a guarded move stops on the vacuum switch.
        joint_speed_rad_s, joint_accel_rad_s2: the joint move home.
        home_joints_rad: the home joint positions (clear of the overhead camera's view).
        suction_bank, suction_output: the digital output that opens the suction valve
            (bank ``tool``, ``standard`` or ``configurable``).
        vacuum_input: the vacuum switch's digital input (``getDigitalInState`` numbers: 0–7 standard,
            8–15 configurable, 16–17 tool).
        vacuum_active_high: the switch reads high when sealed.
        poll_s: how often a guarded move reads the switch.
        timeout_margin_s: how much longer than planned a guarded move may take before it is stopped.
        yaw_steps: rotations about the tool axis tried by ``reachable_tool_pose`` (a cup seals at any yaw).
    """

    host: str = ""
    speed_m_s: float = 0.25
    accel_m_s2: float = 1.2
    guard_speed_m_s: float = 0.05
    stop_accel_m_s2: float = 4.0
    joint_speed_rad_s: float = 0.8
    joint_accel_rad_s2: float = 1.0
    home_joints_rad: tuple[float, ...] = (0.0, -1.571, 1.571, -1.571, -1.571, 0.0)
    suction_bank: str = "tool"
    suction_output: int = 0
    vacuum_input: int = 16
    vacuum_active_high: bool = True
    poll_s: float = 0.008
    timeout_margin_s: float = 2.0
    yaw_steps: int = 12

    def __post_init__(self) -> None:
        if self.suction_bank not in OUTPUT_BANKS:
            raise UnknownNameError("digital output bank", self.suction_bank, OUTPUT_BANKS)
        if len(self.home_joints_rad) != 6:
            raise ConfigError(f"home_joints_rad needs the 6 joint positions of a UR arm, got {len(self.home_joints_rad)}")
        for name in ("speed_m_s", "accel_m_s2", "guard_speed_m_s", "stop_accel_m_s2", "poll_s"):
            if not float(getattr(self, name)) > 0:
                raise ConfigError(f"robot {name} must be positive, got {getattr(self, name)!r}")


class URRobot:
    """A UR arm with a suction cup (see the module docstring).

    Args:
        transport: the controller (``RtdeTransport`` or ``DryRunTransport``).
        workspace: the cell's workspace limits; no command leaves them.
        cfg: speeds, I/O numbers and the home joints.
    """

    def __init__(self, transport: URTransport, workspace: WorkspaceLimits, cfg: URConfig = URConfig()) -> None:
        self._x = transport
        self._ws = workspace
        self.cfg = cfg
        self._suction = False

    @property
    def workspace(self) -> WorkspaceLimits:
        return self._ws

    # reading
    def tool_pose(self) -> np.ndarray:
        return T_from_ur_pose(np.asarray(self._x.getActualTCPPose(), float))

    def vacuum_sealed(self) -> bool:
        level = bool(self._x.getDigitalInState(self.cfg.vacuum_input))
        return self._suction and level == self.cfg.vacuum_active_high

    def time_s(self) -> float:
        return float(self._x.now_s())

    # checks before sending
    def _checked(self, T_base_tool: np.ndarray) -> np.ndarray:
        """The target's ``ur_rtde`` pose; raises (and sends nothing) when the path or the pose is not allowed."""
        T = np.asarray(T_base_tool, float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise WorkspaceViolationError(f"a tool pose is a finite 4x4 transform, got shape {T.shape}")
        why = self._ws.path_violation(segment_points(self.tool_pose()[:3, 3], T[:3, 3]))
        if why is not None:
            raise WorkspaceViolationError(why)
        pose = ur_pose_from_T(T)
        if not self._x.isPoseWithinSafetyLimits(pose.tolist()):
            raise UnreachableError(f"the pose {np.round(pose[:3], 3).tolist()} m is outside the controller's "
                                   "safety limits")
        if not self._x.getInverseKinematicsHasSolution(pose.tolist()):
            raise UnreachableError(f"no joint configuration reaches {np.round(pose[:3], 3).tolist()} m")
        return pose

    def _after(self, ok: bool, what: str) -> None:
        if self._x.isProtectiveStopped():
            p = np.round(self.tool_pose()[:3, 3], 3).tolist()
            raise ProtectiveStopError(f"protective stop during {what}, the tool stopped at {p} m; clear its cause, "
                                      "then recover the robot (unlock the stop and home)")
        if not ok:
            raise CellError(f"the controller refused {what}")

    def reachable_tool_pose(self, T_base_tool: np.ndarray, yaw_search: bool = True) -> np.ndarray | None:
        T = np.asarray(T_base_tool, float)
        if not bool(self._ws.allowed(T[:3, 3])[0]):
            return None
        n = max(1, self.cfg.yaw_steps) if yaw_search else 1
        yaws = [0.0] + [s * k * 2 * np.pi / n for k in range(1, n // 2 + 1) for s in (1, -1)][: n - 1]
        for yaw in yaws:
            Ty = T.copy()
            Ty[:3, :3] = T[:3, :3] @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), yaw)
            pose = ur_pose_from_T(Ty).tolist()
            if self._x.isPoseWithinSafetyLimits(pose) and self._x.getInverseKinematicsHasSolution(pose):
                return Ty
        return None

    # moving
    def move_tool(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> None:
        pose = self._checked(T_base_tool)
        ok = self._x.moveL(pose.tolist(), float(speed_m_s or self.cfg.speed_m_s), self.cfg.accel_m_s2, False)
        self._after(ok, "a linear move")

    def move_tool_until_sealed(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> bool:
        pose = self._checked(T_base_tool)
        speed = float(speed_m_s or self.cfg.guard_speed_m_s)
        dist = float(np.linalg.norm(pose[:3] - self.tool_pose()[:3, 3]))
        deadline = self._x.now_s() + dist / speed + self.cfg.timeout_margin_s
        ok = self._x.moveL(pose.tolist(), speed, self.cfg.accel_m_s2, True)
        self._after(ok, "a guarded move")
        while self._x.getAsyncOperationProgress() >= 0:
            if self.vacuum_sealed():
                self._x.stopL(self.cfg.stop_accel_m_s2)
                break
            if self._x.now_s() > deadline:
                self._x.stopL(self.cfg.stop_accel_m_s2)
                raise CellError(f"a guarded move of {dist * 1e3:.0f} mm at {speed * 1e3:.0f} mm/s did not end in "
                                f"{dist / speed + self.cfg.timeout_margin_s:.1f} s; it was stopped")
            self._x.sleep(self.cfg.poll_s)
        self._after(True, "a guarded move")
        return self.vacuum_sealed()

    def home(self) -> None:
        T = self.tool_pose()
        if T[2, 3] < self._ws.low_z_m:  # first straight up, out of the bin or the tray
            up = T.copy()
            up[2, 3] = min(self._ws.low_z_m + 0.01, self._ws.reach.hi[2])
            self.move_tool(up)
        T_home = T_from_ur_pose(np.asarray(self._x.getForwardKinematics(list(self.cfg.home_joints_rad)), float))
        if not bool(self._ws.allowed(T_home[:3, 3])[0]):
            raise WorkspaceViolationError(f"the home joints put the tool at {np.round(T_home[:3, 3], 3).tolist()} m, "
                                          "outside the workspace; set home_joints_rad to a pose inside it")
        ok = self._x.moveJ(list(self.cfg.home_joints_rad), self.cfg.joint_speed_rad_s, self.cfg.joint_accel_rad_s2,
                           False)
        self._after(ok, "the move home")

    def recover(self) -> None:
        """After a protective stop: unlock it, suction off, and home."""
        if self._x.isProtectiveStopped() and not self._x.unlockProtectiveStop():
            raise ProtectiveStopError("the protective stop could not be unlocked; clear it on the teach pendant")
        self.set_suction(False)
        self.home()

    def wait(self, seconds: float) -> None:
        self._x.sleep(max(0.0, float(seconds)))

    # the tool
    def set_suction(self, on: bool) -> None:
        if not self._x.setDigitalOut(self.cfg.suction_bank, self.cfg.suction_output, bool(on)):
            raise CellError(f"the controller refused to set {self.cfg.suction_bank} output {self.cfg.suction_output}")
        self._suction = bool(on)

    def close(self) -> None:
        try:
            self.set_suction(False)
        finally:
            self._x.close()
