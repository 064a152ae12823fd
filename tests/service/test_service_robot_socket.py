"""Fuzzing the robot socket: random, oversized, partial and binary lines each get an error status or their
connection closed, and other connections keep being served."""

import socket

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from binpick.service.client import LineClient
from binpick.service.codes import Status
from binpick.service.robot_commands import vision_handler
from binpick.service.robot_socket import LineServer


def _reply(sock: socket.socket, data: bytes) -> bytes:
    sock.sendall(data)
    buf = b""
    while not buf.endswith(b"\n"):
        chunk = sock.recv(65536)
        if not chunk:
            return buf
        buf += chunk
    return buf


def test_commands_and_errors(upload_service):
    server = LineServer("127.0.0.1", 0, vision_handler(upload_service)).start()
    try:
        with LineClient("127.0.0.1", server.port) as c:
            assert c.call("PING") == (Status.OK, ["PONG"])
            assert c.call("NEXT")[0] == Status.NOT_READY
            assert c.call("LOOK")[0] == Status.CAPTURE_FAILED  # no camera behind this service
            assert c.call("RESULT OK")[0] == Status.NOT_READY
            assert c.call("RESULT MAYBE")[0] == Status.BAD_REQUEST
            assert c.call("LOOK 1 2 3")[0] == Status.BAD_REQUEST  # a flange pose is 6 numbers
            assert c.call("FROBNICATE")[0] == Status.UNKNOWN_COMMAND == 99
            assert c.call("ROTATION quaternion") == (Status.OK, ["QUATERNION"])
            assert c.call("FORMAT ur")[0] == Status.OK
            status, fields = c.call("STATUS")
            assert status == Status.OK and all(f.lstrip("-").isdigit() for f in fields)
    finally:
        server.stop()


def test_token_required():
    from binpick.service.vision import VisionService
    from binpick.recipes.binpick import BinpickConfig, depth_suction_stage

    svc = VisionService("binpick", depth_suction_stage(None, None, BinpickConfig()))
    server = LineServer("127.0.0.1", 0, vision_handler(svc), token="s3cret").start()
    try:
        with LineClient("127.0.0.1", server.port) as c:
            assert c.call("PING")[0] == Status.OK
            assert c.call("STATUS")[0] == Status.UNAUTHORISED
            assert c.call("AUTH s3cret")[0] == Status.OK
            assert c.call("STATUS")[0] == Status.OK
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
            assert _reply(s, b"AUTH wrong\n").startswith(b"91")
            assert s.recv(10) == b""  # closed after a wrong token
    finally:
        server.stop()


def test_fuzzed_lines_never_stop_the_server(upload_service):
    server = LineServer("127.0.0.1", 0, vision_handler(upload_service)).start()
    watcher = LineClient("127.0.0.1", server.port)
    try:
        @given(st.one_of(st.binary(max_size=300), st.text(max_size=200).map(lambda t: t.encode("utf-8", "replace"))))
        @settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck), database=None,
                  derandomize=True)
        def one_line(data: bytes) -> None:
            line = data.replace(b"\n", b" ") + b"\n"
            with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
                reply = _reply(s, line)
                if reply:  # an answer starts with a status code; otherwise the connection was closed
                    code = int(reply.split(b" ", 1)[0].strip(b"()\n").split(b",")[0])
                    assert code in {int(x) for x in Status}
            assert watcher.call("PING") == (Status.OK, ["PONG"])

        one_line()

        # 1 MB in one line: an error status, then the connection is closed
        with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
            try:
                s.sendall(b"LOOK " + b"9" * (1 << 20) + b"\n")
                got = s.recv(100)
            except (ConnectionResetError, BrokenPipeError):  # closed while the rest was still being sent
                got = b""
            assert got == b"" or got.startswith(b"90 ")
        # a partial line and a hang-up: nothing breaks
        with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
            s.sendall(b"LOO")
        # many requests in one packet: one reply each
        with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
            s.sendall(b"PING\nPING\nNOPE\n")
            data = b""
            while data.count(b"\n") < 3:
                data += s.recv(1000)
            assert data.split(b"\n")[:3] == [b"0 PONG", b"0 PONG", data.split(b"\n")[2]]
            assert data.split(b"\n")[2].startswith(b"99 ")
        assert watcher.call("PING") == (Status.OK, ["PONG"])
    finally:
        watcher.close()
        server.stop()
