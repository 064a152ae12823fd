"""The robot socket's line protocol as pure functions."""

import pytest

from binpick.service.codes import Status
from binpick.service.robot_protocol import MAX_LINE_BYTES, ProtocolError, Reply, format_reply, parse_request


def test_parse_requests():
    assert parse_request(b"ping\r\n").command == "PING"
    r = parse_request(b"LOOK p[0.4, 0.1, 0.2, 0, 3.14, 0]\n")
    assert r.command == "LOOK" and r.args == ("0.4", "0.1", "0.2", "0", "3.14", "0")
    assert parse_request(b"RESULT FAIL no seal").args == ("FAIL", "no", "seal")


@pytest.mark.parametrize("line, status", [
    (b"", Status.BAD_REQUEST), (b"   \n", Status.BAD_REQUEST), (b"\xff\xfe\n", Status.BAD_REQUEST),
    (b"PI\x00NG\n", Status.BAD_REQUEST), (b"x" * (MAX_LINE_BYTES + 1), Status.BAD_REQUEST),
    (b"123 abc\n", Status.UNKNOWN_COMMAND), (b"#!?\n", Status.UNKNOWN_COMMAND)])
def test_bad_lines(line, status):
    with pytest.raises(ProtocolError) as e:
        parse_request(line)
    assert e.value.status == status


def test_reply_styles():
    reply = Reply(Status.OBJECT_FOUND, (3, 0, 412.5, -3.14159, 0.00012, "cuboid"))
    assert format_reply(reply) == b"1 3 0 412.5 -3.1416 0.00012 cuboid\n"
    assert format_reply(reply, "ur") == b"(1,3,0,412.5,-3.1416,0.00012)\n"
    assert format_reply(Reply(Status.UNKNOWN_COMMAND, ("bad\nline",))) == b"99 bad line\n"
