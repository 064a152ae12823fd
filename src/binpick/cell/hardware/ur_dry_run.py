"""A dry-run UR transport: a kinematic stand-in for the controller that records every command it is sent.

It moves the TCP along straight lines at the commanded speed on a simulated clock (asynchronous moves
advance as the driver sleeps), answers reach and safety-limit queries from a reach shell and an optional
box, reads digital inputs from a function of the TCP pose and the outputs, and can be told to protective-stop
in the middle of the next move. Nothing here touches a network; it is what the driver's tests and
``binpick cell check --dry-run`` run on.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from binpick.cell.hardware.ur_transport import OUTPUT_BANKS
from binpick.errors import UnknownNameError
from binpick.geometry.robot_pose import R_from_rotvec, rotvec_from_R

__all__ = ["SentCommand", "DryRunTransport"]

DigitalIn = Callable[[int, np.ndarray, Mapping[tuple[str, int], bool]], bool]
"""``(input id, TCP pose [x, y, z, rx, ry, rz], output levels by (bank, id)) → level``."""


@dataclass(frozen=True)
class SentCommand:
    """One command the driver sent: its ``ur_rtde`` name, arguments and the dry run's clock at sending."""

    name: str
    args: tuple
    t_s: float


def _interpolate(p0: np.ndarray, p1: np.ndarray, s: float) -> np.ndarray:
    """The pose ``s`` ∈ [0, 1] of the way from ``p0`` to ``p1`` (straight line, rotation about one axis)."""
    R0, R1 = R_from_rotvec(p0[3:]), R_from_rotvec(p1[3:])
    R = R0 @ R_from_rotvec(s * rotvec_from_R(R0.T @ R1))
    return np.r_[p0[:3] + s * (p1[:3] - p0[:3]), rotvec_from_R(R)]


class DryRunTransport:
    """The controller, simulated kinematically (see the module docstring).

    Args:
        home_q: the home joint positions, radians; ``getForwardKinematics`` knows only these.
        home_pose: the TCP pose at ``home_q`` (``[x, y, z, rx, ry, rz]``, metres, radians).
        reach_m: ``(inner, outer)`` radii of the shell about the base origin where IK has a solution.
        safety_box_m: ``((lo xyz), (hi xyz))`` the controller's safety limits, None: no limits.
        digital_in: the digital inputs' levels (None: all low).
        joint_move_s: how long a joint move takes.
    """

    def __init__(self, home_q: Sequence[float], home_pose: Sequence[float],
                 reach_m: tuple[float, float] = (0.15, 0.85),
                 safety_box_m: tuple[Sequence[float], Sequence[float]] | None = None,
                 digital_in: DigitalIn | None = None, joint_move_s: float = 2.0) -> None:
        self.home_q = np.asarray(home_q, float)
        self.home_pose = np.asarray(home_pose, float)
        self.reach_m = reach_m
        self.safety_box_m = safety_box_m
        self.digital_in = digital_in
        self.joint_move_s = joint_move_s
        self.sent: list[SentCommand] = []
        self.outputs: dict[tuple[str, int], bool] = {}
        self._t = 0.0
        self._pose = self.home_pose.copy()
        self._motion: tuple[np.ndarray, np.ndarray, float, float] | None = None  # p0, p1, t0, duration
        self._stop_next = False
        self._stopped = False

    # what the driver sends
    def _send(self, name: str, *args) -> None:
        self.sent.append(SentCommand(name, tuple(args), self._t))

    def _settle(self) -> None:
        """Bring an asynchronous move up to the clock."""
        if self._motion is None:
            return
        p0, p1, t0, dur = self._motion
        s = 1.0 if dur <= 0 else min(1.0, (self._t - t0) / dur)
        self._pose = _interpolate(p0, p1, s)
        if s >= 1.0:
            self._motion = None

    def moveL(self, pose, speed, acceleration, asynchronous=False):
        self._send("moveL", [float(v) for v in pose], float(speed), float(acceleration), bool(asynchronous))
        self._settle()
        if self._stopped or speed <= 0:
            return False
        p1 = np.asarray(pose, float)
        angle = float(np.linalg.norm(rotvec_from_R(R_from_rotvec(self._pose[3:]).T @ R_from_rotvec(p1[3:]))))
        dur = max(float(np.linalg.norm(p1[:3] - self._pose[:3])) / float(speed), angle / 1.0)
        if self._stop_next:  # a protective stop half-way
            self._stop_next, self._stopped = False, True
            self._t += dur / 2
            self._pose = _interpolate(self._pose, p1, 0.5)
            return False
        if asynchronous:
            self._motion = (self._pose.copy(), p1, self._t, dur)
            return True
        self._t += dur
        self._pose = p1
        return True

    def moveJ(self, q, speed, acceleration, asynchronous=False):
        self._send("moveJ", [float(v) for v in q], float(speed), float(acceleration), bool(asynchronous))
        self._settle()
        if self._stopped:
            return False
        self._motion = None
        self._pose = np.asarray(self.getForwardKinematics(q), float)
        self._t += self.joint_move_s
        return True

    def stopL(self, a):
        self._send("stopL", float(a))
        self._settle()
        self._motion = None

    def setDigitalOut(self, bank, output_id, level):
        if bank not in OUTPUT_BANKS:
            raise UnknownNameError("digital output bank", bank, OUTPUT_BANKS)
        self._send("setDigitalOut", bank, int(output_id), bool(level))
        self.outputs[(bank, int(output_id))] = bool(level)
        return True

    def unlockProtectiveStop(self):
        self._send("unlockProtectiveStop")
        self._stopped = False
        return True

    # what it reads
    def getAsyncOperationProgress(self):
        self._settle()
        return -1 if self._motion is None else 0

    def isPoseWithinSafetyLimits(self, pose):
        if self.safety_box_m is None:
            return True
        p = np.asarray(pose, float)[:3]
        return bool(np.all(p >= np.asarray(self.safety_box_m[0])) and np.all(p <= np.asarray(self.safety_box_m[1])))

    def getInverseKinematicsHasSolution(self, pose):
        r = float(np.linalg.norm(np.asarray(pose, float)[:3]))
        return self.reach_m[0] <= r <= self.reach_m[1]

    def getForwardKinematics(self, q):
        if not np.allclose(np.asarray(q, float), self.home_q, atol=1e-6):
            raise ValueError("the dry-run transport knows the TCP pose of the home joints only")
        return self.home_pose.tolist()

    def getActualTCPPose(self):
        self._settle()
        return self._pose.tolist()

    def getDigitalInState(self, input_id):
        self._settle()
        return bool(self.digital_in and self.digital_in(int(input_id), self._pose.copy(), dict(self.outputs)))

    def isProtectiveStopped(self):
        return self._stopped

    # the clock
    def now_s(self):
        return self._t

    def sleep(self, seconds):
        self._t += max(0.0, float(seconds))

    def close(self):
        self._send("close")

    # fault injection
    def protective_stop_next_move(self) -> None:
        """Make the next ``moveL`` stop half-way on a protective stop (cleared by ``unlockProtectiveStop``)."""
        self._stop_next = True
