"""What every socket connection carries (its reply style, rotation convention and whether it gave the
token), and the commands both sockets share: ``PING``, ``AUTH``, ``FORMAT``, ``ROTATION``, ``QUIT``."""

from __future__ import annotations

import hmac
from dataclasses import dataclass

import numpy as np

from binpick.geometry.robot_pose import ROTATION_CONVENTIONS, T_from_robot_pose, robot_pose_from_T
from binpick.service.codes import Status
from binpick.service.robot_protocol import STYLES, ProtocolError, Reply, Request, parse_numbers

__all__ = ["Session", "shared_command", "pose_fields", "pose_arg", "OPEN_COMMANDS"]

OPEN_COMMANDS = ("PING", "AUTH", "QUIT")  # answered before the token is given


@dataclass
class Session:
    """One connection's settings (mutable: ``FORMAT`` and ``ROTATION`` change them)."""

    token: str | None = None
    authed: bool = False
    style: str = "ascii"
    rotation: str = "axis_angle"

    def __post_init__(self) -> None:
        self.authed = self.authed or self.token is None


def pose_fields(T: np.ndarray, session: Session) -> tuple[float, ...]:
    """A pose as reply fields: millimetres and the connection's rotation convention."""
    return tuple(round(float(v), 4) for v in robot_pose_from_T(T, session.rotation))


def pose_arg(args: tuple[str, ...], session: Session, what: str) -> np.ndarray:
    """A pose from request arguments in the connection's convention → ``(4, 4)`` metres."""
    values = parse_numbers(args, 3 + ROTATION_CONVENTIONS[session.rotation], f"{what} ({session.rotation})")
    try:
        return T_from_robot_pose(np.asarray(values), session.rotation)
    except ValueError as e:
        raise ProtocolError(Status.BAD_REQUEST, f"{what}: {e}") from None


def shared_command(req: Request, session: Session) -> Reply | None:
    """The reply to a shared command, an UNAUTHORISED reply while the token is missing, or None (the
    socket's own commands)."""
    c, a = req.command, req.args
    if c == "PING":
        return Reply(Status.OK, ("PONG",))
    if c == "QUIT":
        return Reply(Status.OK, ("BYE",), close=True)
    if c == "AUTH":
        if session.token is None:
            return Reply(Status.OK, ("no token needed",))
        if len(a) == 1 and hmac.compare_digest(a[0].encode(), session.token.encode()):
            session.authed = True
            return Reply(Status.OK, ("authorised",))
        return Reply(Status.UNAUTHORISED, ("wrong token",), close=True)
    if not session.authed:
        return Reply(Status.UNAUTHORISED, ("send AUTH <token> first",))
    if c == "FORMAT":
        if len(a) != 1 or a[0].lower() not in STYLES:
            raise ProtocolError(Status.BAD_REQUEST, f"FORMAT takes one of {', '.join(s.upper() for s in STYLES)}")
        session.style = a[0].lower()
        return Reply(Status.OK, (session.style.upper(),))
    if c == "ROTATION":
        if len(a) != 1 or a[0].lower() not in ROTATION_CONVENTIONS:
            raise ProtocolError(Status.BAD_REQUEST,
                                f"ROTATION takes one of {', '.join(r.upper() for r in ROTATION_CONVENTIONS)}")
        session.rotation = a[0].lower()
        return Reply(Status.OK, (session.rotation.upper(),))
    return None
