"""The robot socket's status codes: the first number of every reply (``docs/robot-protocol.md``)."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["Status"]


class Status(IntEnum):
    """What a reply says. A robot program branches on the number; the name is for people."""

    OK = 0  # done (PING, RESULT, STATUS, a robot-side command)
    OBJECT_FOUND = 1  # LOOK found candidates / NEXT: here is a pick
    NO_OBJECTS = 2  # nothing (more) to pick, but the bin does not match its empty reference
    BIN_EMPTY = 3  # nothing to pick and the bin matches its empty reference
    CAPTURE_FAILED = 4  # the camera could not deliver a frame
    NOT_READY = 5  # NEXT before any LOOK, RESULT without a pick handed out
    MOTION_FAILED = 6  # robot side: the move was refused (workspace) or failed (unreachable)
    PROTECTIVE_STOP = 7  # robot side: the robot stopped on a protective stop; RECOVER before moving again
    BAD_REQUEST = 90  # a known command with wrong arguments, an over-long or undecodable line
    UNAUTHORISED = 91  # a token is required and was not given (AUTH TOKEN)
    INTERNAL_ERROR = 98  # the service failed on a valid request (it keeps serving)
    UNKNOWN_COMMAND = 99
