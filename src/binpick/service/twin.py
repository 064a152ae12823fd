"""The digital twin's robot side: a line socket that plays the robot controller over a
:class:`~binpick.cell.interface.Cell` (the simulated cell behind ``binpick serve --sim``).

A robot program written against the vision socket and this one empties a simulated bin end to end, so it
can be tested without hardware. Commands (poses in the connection's convention, millimetres; speeds in
mm/s):

* ``MOVEL <pose> [speed]``: a straight tool move; ``6`` when refused (workspace) or unreachable.
* ``MOVEL_SEAL <pose> [speed]``: a guarded move that stops as soon as the vacuum switch reads sealed
  (suction must be on); replies ``0 1`` sealed or ``0 0``.
* ``SUCTION ON|OFF``, ``VACUUM`` (``0 1`` sealed / ``0 0``), ``HOME``, ``POSE`` (the tool pose),
  ``WAIT <s>``, ``PLACE_POSE`` (the taught drop pose over the tray);
* and the shared ``PING``, ``AUTH``, ``FORMAT``, ``ROTATION``, ``QUIT``.

The cell's own checks hold: a move outside the workspace limits is refused before the arm moves.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from binpick.cell.interface import Cell
from binpick.errors import CellError, ProtectiveStopError
from binpick.geometry.transforms import make_T
from binpick.service.codes import Status
from binpick.service.robot_protocol import ProtocolError, Reply, Request, parse_numbers
from binpick.service.session import Session, pose_arg, pose_fields, shared_command

__all__ = ["TWIN_COMMANDS", "twin_handler", "place_pose"]

TWIN_COMMANDS = ("MOVEL", "MOVEL_SEAL", "SUCTION", "VACUUM", "HOME", "POSE", "WAIT", "PLACE_POSE", "RECOVER",
                 "PING", "AUTH", "FORMAT", "ROTATION", "QUIT")
R_DOWN = np.diag([1.0, -1.0, -1.0])  # tool +z straight down


def place_pose(cell: Cell, clearance_m: float = 0.1) -> np.ndarray:
    """``(4, 4)`` the drop pose: over the tray's centre, ``clearance_m`` above its rim, tool pointing down."""
    tray = cell.describe().tray
    return make_T(R_DOWN, np.r_[tray.center_xy_m, tray.rim_z_m + clearance_m])


def _move_args(req: Request, session: Session) -> tuple[np.ndarray, float | None]:
    from binpick.geometry.robot_pose import ROTATION_CONVENTIONS

    n = 3 + ROTATION_CONVENTIONS[session.rotation]
    if len(req.args) not in (n, n + 1):
        raise ProtocolError(Status.BAD_REQUEST, f"{req.command} takes a pose ({n} numbers) and an optional speed "
                                                "in mm/s")
    T = pose_arg(req.args[:n], session, req.command)
    speed = None
    if len(req.args) == n + 1:
        (v,) = parse_numbers(req.args[n:], 1, "speed")
        if v <= 0:
            raise ProtocolError(Status.BAD_REQUEST, "speed must be > 0 mm/s")
        speed = 1e-3 * v
    return T, speed


def twin_handler(cell: Cell, lock: threading.RLock) -> Callable[[Request, Session], Reply]:
    """The robot-side socket's request → reply function over ``cell`` (``lock`` shared with the vision
    service: the simulation is one)."""

    def handle(req: Request, session: Session) -> Reply:
        shared = shared_command(req, session)
        if shared is not None:
            return shared
        c, a = req.command, req.args
        with lock:
            try:
                if c in ("MOVEL", "MOVEL_SEAL"):
                    T, speed = _move_args(req, session)
                    if c == "MOVEL":
                        cell.move_tool(T, speed)
                        return Reply(Status.OK)
                    return Reply(Status.OK, (int(cell.move_tool_until_sealed(T, speed)),))
                if c == "SUCTION":
                    if len(a) != 1 or a[0].upper() not in ("ON", "OFF"):
                        raise ProtocolError(Status.BAD_REQUEST, "SUCTION takes ON or OFF")
                    cell.set_suction(a[0].upper() == "ON")
                    return Reply(Status.OK)
                if c == "VACUUM":
                    return Reply(Status.OK, (int(cell.vacuum_sealed()),))
                if c == "HOME":
                    cell.home()
                    return Reply(Status.OK)
                if c == "POSE":
                    return Reply(Status.OK, pose_fields(cell.tool_pose(), session))
                if c == "WAIT":
                    (s,) = parse_numbers(a, 1, "WAIT (seconds)")
                    if not 0 <= s <= 60:
                        raise ProtocolError(Status.BAD_REQUEST, "WAIT takes 0 to 60 seconds")
                    cell.wait(s)
                    return Reply(Status.OK)
                if c == "PLACE_POSE":
                    return Reply(Status.OK, pose_fields(place_pose(cell), session))
                if c == "RECOVER":
                    cell.recover()
                    return Reply(Status.OK)
            except ProtectiveStopError as e:
                return Reply(Status.PROTECTIVE_STOP, (str(e)[:200],))
            except CellError as e:
                return Reply(Status.MOTION_FAILED, (str(e)[:200],))
        return Reply(Status.UNKNOWN_COMMAND, (f"unknown command; valid: {' '.join(TWIN_COMMANDS)}",))

    return handle
