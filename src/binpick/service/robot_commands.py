"""The robot socket's commands on a :class:`~binpick.service.vision.VisionService`
(``docs/robot-protocol.md``): ``LOOK``, ``NEXT``, ``RESULT``, ``STATUS``, and the shared ones."""

from __future__ import annotations

from collections.abc import Callable

from binpick.service.codes import Status
from binpick.service.robot_protocol import ProtocolError, Reply, Request
from binpick.service.session import Session, pose_arg, pose_fields, shared_command
from binpick.service.vision import VisionService

__all__ = ["VISION_COMMANDS", "vision_handler"]

VISION_COMMANDS = ("LOOK", "NEXT", "RESULT", "STATUS", "PING", "AUTH", "FORMAT", "ROTATION", "QUIT")


def _look(svc: VisionService, req: Request, session: Session) -> Reply:
    flange = pose_arg(req.args, session, "LOOK's flange pose") if req.args else None
    r = svc.look(flange)
    return Reply(r.status, (r.look_id, r.candidates) if session.style == "ur" else (r.look_id, r.candidates, r.message))


def _next(svc: VisionService, req: Request, session: Session) -> Reply:
    if req.args:
        raise ProtocolError(Status.BAD_REQUEST, "NEXT takes no arguments")
    status, h, why = svc.next()
    if h is None:
        return Reply(status, () if session.style == "ur" else (why,))
    fields = (h.look_id, h.index, *pose_fields(h.T_pick, session), *pose_fields(h.T_approach, session),
              round(float(h.candidate.score), 4))
    if session.style == "ascii":
        fields += (h.candidate.class_name or "-",)
    return Reply(status, fields)


def _result(svc: VisionService, req: Request, session: Session) -> Reply:
    if not req.args or req.args[0].upper() not in ("OK", "FAIL"):
        raise ProtocolError(Status.BAD_REQUEST, "RESULT takes OK or FAIL, then an optional reason word")
    status, reason = svc.result(req.args[0].upper() == "OK", "_".join(req.args[1:])[:80])
    return Reply(status, () if session.style == "ur" else (reason,))


def _status(svc: VisionService, req: Request, session: Session) -> Reply:
    s = svc.status()
    if session.style == "ur":
        return Reply(Status.OK, (s["look_id"], s["remaining"], s["picked"], s["failed"]))
    keys = ("recipe", "look_id", "last_status", "remaining", "picked", "failed", "capture_failed")
    return Reply(Status.OK, tuple(f"{k}={s[k]}" for k in keys))


_COMMANDS: dict[str, Callable[[VisionService, Request, Session], Reply]] = {
    "LOOK": _look, "NEXT": _next, "RESULT": _result, "STATUS": _status}


def vision_handler(svc: VisionService) -> Callable[[Request, Session], Reply]:
    """The robot socket's request → reply function over ``svc``."""

    def handle(req: Request, session: Session) -> Reply:
        shared = shared_command(req, session)
        if shared is not None:
            return shared
        fn = _COMMANDS.get(req.command)
        if fn is None:
            return Reply(Status.UNKNOWN_COMMAND, (f"unknown command; valid: {' '.join(VISION_COMMANDS)}",))
        return fn(svc, req, session)

    return handle
