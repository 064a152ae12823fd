"""The robot socket's line protocol, as pure functions: a request line → :class:`Request`, a
:class:`Reply` → a reply line. The transport is :mod:`binpick.service.robot_socket`; the meaning of each
command is :mod:`binpick.service.robot_commands`. Specified in ``docs/robot-protocol.md``.

A request is one ASCII line: a command word, then arguments separated by spaces or commas (so that
URScript's ``to_str`` of a pose, ``p[0.4, 0.1, 0.2, 0, 3.14, 0]``, may be pasted as is). A reply is one
line that starts with the numeric :class:`~binpick.service.codes.Status`. In the ``ascii`` style the fields
follow separated by spaces; in the ``ur`` style the whole reply is ``(code,f1,f2,…)``, numbers only, which
URScript's ``socket_read_ascii_float`` reads in one call.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from binpick.service.codes import Status

__all__ = ["MAX_LINE_BYTES", "STYLES", "Request", "Reply", "ProtocolError", "parse_request", "format_reply",
           "parse_numbers"]

MAX_LINE_BYTES = 4096
STYLES = ("ascii", "ur")
_SEP = re.compile(r"[\s,\[\]()]+")
_WORD = re.compile(r"^[A-Z][A-Z_]*$")


@dataclass(frozen=True)
class Request:
    """A parsed request: the command in capitals and its argument tokens (``p[`` prefixes removed)."""

    command: str
    args: tuple[str, ...] = ()


@dataclass(frozen=True)
class Reply:
    """A reply: its status and its fields (numbers, or words in the ``ascii`` style)."""

    status: Status
    fields: tuple[object, ...] = ()
    close: bool = False  # close the connection after sending


class ProtocolError(ValueError):
    """A line that is not a request: ``status`` says which kind (bad request or unknown command)."""

    def __init__(self, status: Status, message: str) -> None:
        super().__init__(message)
        self.status = status


def parse_request(line: bytes) -> Request:
    """One request line (without or with its ``\\n`` / ``\\r\\n``) → :class:`Request`; raises
    :class:`ProtocolError` for an over-long, non-ASCII, control-character or empty line, or one whose
    first word is not a command word."""
    if len(line) > MAX_LINE_BYTES:
        raise ProtocolError(Status.BAD_REQUEST, f"line longer than {MAX_LINE_BYTES} bytes")
    try:
        text = line.decode("ascii").strip()
    except UnicodeDecodeError:
        raise ProtocolError(Status.BAD_REQUEST, "the line is not ASCII text") from None
    if any(ord(ch) < 32 and ch != "\t" for ch in text):
        raise ProtocolError(Status.BAD_REQUEST, "the line holds control characters")
    tokens = [t for t in _SEP.split(text.replace("p[", "[")) if t]
    if not tokens:
        raise ProtocolError(Status.BAD_REQUEST, "empty request; send a command such as PING")
    command = tokens[0].upper()
    if not _WORD.match(command):
        raise ProtocolError(Status.UNKNOWN_COMMAND, f"{tokens[0][:40]!r} is not a command word")
    return Request(command, tuple(tokens[1:]))


def parse_numbers(args: tuple[str, ...], count: int, what: str) -> list[float]:
    """``count`` finite numbers from ``args``; raises :class:`ProtocolError` (bad request) naming ``what``."""
    if len(args) != count:
        raise ProtocolError(Status.BAD_REQUEST, f"{what} takes {count} numbers, got {len(args)}")
    try:
        values = [float(a) for a in args]
    except ValueError:
        raise ProtocolError(Status.BAD_REQUEST, f"{what}: {', '.join(args)[:60]!r} are not all numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise ProtocolError(Status.BAD_REQUEST, f"{what}: numbers must be finite")
    return values


def _number(v: object) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}" if abs(v) < 1e-3 else f"{v:.4f}".rstrip("0").rstrip(".") or "0"
    return ""


def format_reply(reply: Reply, style: str = "ascii") -> bytes:
    """The reply line, ``\\n``-terminated. In the ``ur`` style fields that are not numbers are left out."""
    if style == "ur":
        nums = [str(int(reply.status))] + [_number(f) for f in reply.fields if _number(f)]
        return ("(" + ",".join(nums) + ")\n").encode("ascii")
    words = [str(int(reply.status))]
    for f in reply.fields:
        s = _number(f) or str(f)
        words.append(s.encode("ascii", "replace").decode("ascii").replace("\n", " ").replace("\r", " "))
    return (" ".join(words) + "\n").encode("ascii")
