"""The Python reference client of the robot socket and of the twin's robot-side socket, and the reference
robot program (:func:`pick_until_empty`) that a URScript, KRL or RAPID program mirrors
(``docs/robot-protocol.md``).

The socket clients need only the standard library and numpy; the program plans its lifts with binpick's own
geometry (:func:`~binpick.control.suction_pick.pointing_down_above`), as the in-cell recipes do.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from binpick.control.suction_pick import pointing_down_above
from binpick.geometry.robot_pose import T_from_robot_pose, robot_pose_from_T
from binpick.service.codes import Status

__all__ = ["LineClient", "VisionClient", "RobotClient", "Pick", "ProgramConfig", "pick_until_empty"]


class LineClient:
    """One TCP connection: a request line out, a reply line back (``(status, fields)``)."""

    def __init__(self, host: str, port: int, timeout_s: float = 60.0, token: str | None = None) -> None:
        self.sock = socket.create_connection((host, port), timeout=timeout_s)
        self.file = self.sock.makefile("rb")
        if token is not None:
            status, fields = self.call(f"AUTH {token}")
            if status != Status.OK:
                raise ConnectionError(f"the service refused the token: {' '.join(fields)}")

    def call(self, line: str) -> tuple[int, list[str]]:
        self.sock.sendall(line.encode("ascii") + b"\n")
        reply = self.file.readline()
        if not reply:
            raise ConnectionError("the service closed the connection")
        text = reply.decode("ascii").strip()
        if text.startswith("("):  # the ur style: (code,f1,f2,...)
            words = text.strip("()").split(",")
        else:
            words = text.split()
        return int(words[0]), words[1:]

    def close(self) -> None:
        try:
            self.call("QUIT")
        except (OSError, ConnectionError):
            pass
        self.file.close()
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def _pose_text(T: np.ndarray) -> str:
    return " ".join(f"{v:.5f}" for v in robot_pose_from_T(T, "axis_angle"))


@dataclass(frozen=True)
class Pick:
    """A pick the vision socket handed out: ``T_base_tool`` of the pick and of its stand-off (metres)."""

    look_id: int
    index: int
    T_pick: np.ndarray
    T_approach: np.ndarray
    score: float
    class_name: str | None


class VisionClient(LineClient):
    """The robot socket (axis-angle poses, the ascii style)."""

    def look(self, T_base_flange: np.ndarray | None = None) -> tuple[int, int]:
        """``(status, candidates)``."""
        status, f = self.call("LOOK" + ("" if T_base_flange is None else " " + _pose_text(T_base_flange)))
        return status, int(f[1]) if status in (Status.OBJECT_FOUND, Status.NO_OBJECTS, Status.BIN_EMPTY) else 0

    def next(self) -> tuple[int, Pick | None]:
        status, f = self.call("NEXT")
        if status != Status.OBJECT_FOUND:
            return status, None
        v = [float(x) for x in f[2:15]]
        return status, Pick(int(f[0]), int(f[1]), T_from_robot_pose(np.asarray(v[:6])),
                            T_from_robot_pose(np.asarray(v[6:12])), v[12], None if f[15] == "-" else f[15])

    def result(self, ok: bool, reason: str = "") -> int:
        return self.call(f"RESULT {'OK' if ok else 'FAIL'} {reason}".strip())[0]

    def status(self) -> dict[str, str]:
        _s, f = self.call("STATUS")
        return dict(w.split("=", 1) for w in f if "=" in w)


class RobotClient(LineClient):
    """The twin's robot-side socket (what a robot controller does)."""

    def movel(self, T: np.ndarray, speed_m_s: float) -> int:
        return self.call(f"MOVEL {_pose_text(T)} {1e3 * speed_m_s:.1f}")[0]

    def movel_seal(self, T: np.ndarray, speed_m_s: float) -> tuple[int, bool]:
        status, f = self.call(f"MOVEL_SEAL {_pose_text(T)} {1e3 * speed_m_s:.1f}")
        return status, bool(status == Status.OK and f and f[0] == "1")

    def suction(self, on: bool) -> int:
        return self.call(f"SUCTION {'ON' if on else 'OFF'}")[0]

    def vacuum(self) -> bool:
        status, f = self.call("VACUUM")
        return status == Status.OK and f[0] == "1"

    def home(self) -> int:
        return self.call("HOME")[0]

    def recover(self) -> int:
        """After a protective stop: clear it, suction off, home."""
        return self.call("RECOVER")[0]

    def wait(self, seconds: float) -> int:
        return self.call(f"WAIT {seconds:.3f}")[0]

    def place_pose(self) -> np.ndarray:
        _s, f = self.call("PLACE_POSE")
        return T_from_robot_pose(np.asarray([float(x) for x in f]))


@dataclass(frozen=True)
class ProgramConfig:
    """The reference program's motion settings (metres, m/s, seconds)."""

    transit_z_m: float = 0.26
    overtravel_m: float = 0.01
    transit_speed_m_s: float = 1.0
    descend_speed_m_s: float = 0.15
    lift_speed_m_s: float = 0.5
    seal_wait_s: float = 0.25
    release_wait_s: float = 0.15
    max_cycles: int = 200
    max_attempts: int | None = None  # stop after this many picks (None: when the bin is done)
    max_blind_looks: int = 2
    max_capture_failures: int = 3


@dataclass
class ProgramRun:
    """What the reference program did."""

    attempts: int = 0
    picked: int = 0
    looks: int = 0
    stop: str = ""
    reasons: dict[str, int] = field(default_factory=dict)
    capture_failures: int = 0  # looks answered CAPTURE_FAILED (looked again)
    stops_recovered: int = 0  # protective stops the program recovered from (RECOVER), in picks or homing

    @property
    def success_rate(self) -> float:
        return self.picked / self.attempts if self.attempts else 0.0


class _Stopped(Exception):
    """The robot stopped on a protective stop during a pick (and was recovered)."""


def _moved(robot: RobotClient, status: int) -> int:
    """``status`` of a move; a protective stop is recovered (RECOVER: clear, suction off, home) and ends
    the pick."""
    if status == Status.PROTECTIVE_STOP:
        robot.recover()
        raise _Stopped
    return status


def _one_pick(robot: RobotClient, pick: Pick, place: np.ndarray, cfg: ProgramConfig) -> str:
    """Run one pick; the reason word it reports (``picked`` on success)."""
    try:
        return _pick_moves(robot, pick, place, cfg)
    except _Stopped:
        return "protective_stop"


def _pick_moves(robot: RobotClient, pick: Pick, place: np.ndarray, cfg: ProgramConfig) -> str:
    if _moved(robot, robot.movel(pointing_down_above(pick.T_approach, cfg.transit_z_m),
                                 cfg.transit_speed_m_s)) != Status.OK:
        return "motion_failed"
    if _moved(robot, robot.movel(pick.T_approach, cfg.transit_speed_m_s)) != Status.OK:
        return "motion_failed"
    robot.suction(True)
    T_end = pick.T_pick.copy()
    T_end[:3, 3] += cfg.overtravel_m * T_end[:3, 2]
    status, sealed = robot.movel_seal(T_end, cfg.descend_speed_m_s)
    if _moved(robot, status) != Status.OK:
        status, sealed = robot.movel_seal(pick.T_pick, cfg.descend_speed_m_s)
        _moved(robot, status)
    if not sealed:
        robot.wait(cfg.seal_wait_s)
        sealed = robot.vacuum()
    if not sealed:
        robot.suction(False)
        _moved(robot, robot.movel(pick.T_approach, cfg.lift_speed_m_s))
        return "no_seal"
    if _moved(robot, robot.movel(pointing_down_above(pick.T_pick, cfg.transit_z_m), cfg.lift_speed_m_s)) != Status.OK:
        robot.suction(False)
        return "motion_failed"
    if not robot.vacuum():
        robot.suction(False)
        return "dropped_during_lift"
    _moved(robot, robot.movel(place, cfg.transit_speed_m_s))
    if not robot.vacuum():
        robot.suction(False)
        return "dropped_in_transport"
    robot.suction(False)
    robot.wait(cfg.release_wait_s)
    return "picked"


def pick_until_empty(vision: VisionClient, robot: RobotClient, cfg: ProgramConfig = ProgramConfig(),
                     say: Callable[[str], None] = lambda _m: None) -> ProgramRun:
    """The reference robot program: home, LOOK, NEXT, pick, place, RESULT; until the service says the bin
    is empty (or nothing is pickable for ``max_blind_looks`` looks in a row)."""
    run = ProgramRun()
    place = robot.place_pose()
    blind = captures = 0
    for _ in range(cfg.max_cycles):
        if cfg.max_attempts is not None and run.attempts >= cfg.max_attempts:
            run.stop = "attempt_limit"
            break
        if robot.home() == Status.PROTECTIVE_STOP:  # out of the camera's view (recovered first if stopped)
            robot.recover()
            run.stops_recovered += 1
        status, n = vision.look()
        run.looks += 1
        if status == Status.BIN_EMPTY:
            run.stop = "bin_empty"
            break
        if status == Status.CAPTURE_FAILED:
            captures += 1
            run.capture_failures += 1
            if captures >= cfg.max_capture_failures:
                run.stop = "capture_failed"
                break
            continue
        captures = 0
        status, pick = vision.next()
        if pick is None:
            blind += 1
            if blind >= cfg.max_blind_looks:
                run.stop = "nothing_pickable"
                break
            continue
        blind = 0
        reason = _one_pick(robot, pick, place, cfg)
        run.attempts += 1
        run.picked += reason == "picked"
        run.reasons[reason] = run.reasons.get(reason, 0) + 1
        run.stops_recovered += reason == "protective_stop"
        vision.result(reason == "picked", reason)
        say(f"attempt {run.attempts}: {reason}")
    else:
        run.stop = "cycle_limit"
    robot.home()
    return run
