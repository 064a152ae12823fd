"""A TCP server of one ASCII line per request and per reply, one thread per connection.

It serves a ``(Request, Session) → Reply`` function (:mod:`~binpick.service.robot_commands` for the vision
socket, :mod:`~binpick.service.twin` for the robot-side one). A line longer than
:data:`~binpick.service.robot_protocol.MAX_LINE_BYTES` gets a bad-request reply and its connection is
closed (the rest of it cannot be told from the next request); an undecodable or unknown line gets its
error status and the connection goes on; a handler that raises answers ``98`` and the server keeps
serving every other connection. Connections idle for ``idle_timeout_s`` are closed.
"""

from __future__ import annotations

import logging
import socket
import socketserver
import threading
from collections.abc import Callable

from binpick.errors import ConfigError
from binpick.service.codes import Status
from binpick.service.robot_protocol import MAX_LINE_BYTES, ProtocolError, Reply, Request, format_reply, parse_request
from binpick.service.session import OPEN_COMMANDS, Session

__all__ = ["LineServer"]

log = logging.getLogger(__name__)
Handler = Callable[[Request, Session], Reply]


class _Server(socketserver.ThreadingTCPServer):
    daemon_threads = True
    allow_reuse_address = True
    block_on_close = False


class LineServer:
    """The line server (see the module docstring); :meth:`start` binds and serves in a thread.

    Args:
        host, port: where to listen (port 0: a free one, :attr:`port` says which).
        handler: request → reply.
        token: when set, a connection must send ``AUTH <token>`` before any other command.
        name: for log lines.
        idle_timeout_s: a connection silent this long is closed.
        max_connections: connections beyond this many are refused (closed at once).
    """

    def __init__(self, host: str, port: int, handler: Handler, token: str | None = None, name: str = "robot",
                 idle_timeout_s: float = 600.0, max_connections: int = 16) -> None:
        self.host, self.handler, self.token, self.name = host, handler, token, name
        self.idle_timeout_s, self.max_connections = idle_timeout_s, max_connections
        self._active = 0
        self._count_lock = threading.Lock()
        outer = self

        class _Conn(socketserver.StreamRequestHandler):
            def handle(self) -> None:
                outer._serve(self)

        try:
            self._server = _Server((host, port), _Conn)
        except OSError as e:
            raise ConfigError(f"the {name} socket cannot listen on {host}:{port} ({e.strerror}); choose another "
                              "port") from None
        self.port = int(self._server.server_address[1])
        self._thread: threading.Thread | None = None

    def start(self) -> LineServer:
        self._thread = threading.Thread(target=self._server.serve_forever, name=f"{self.name}-socket", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()

    def _serve(self, conn: socketserver.StreamRequestHandler) -> None:
        with self._count_lock:
            if self._active >= self.max_connections:
                conn.wfile.write(format_reply(Reply(Status.BAD_REQUEST, ("too many connections",))))
                return
            self._active += 1
        try:
            conn.connection.settimeout(self.idle_timeout_s)
            session = Session(token=self.token)
            while True:
                try:
                    line = conn.rfile.readline(MAX_LINE_BYTES + 1)
                except (TimeoutError, socket.timeout, OSError):
                    return
                if not line:
                    return
                if len(line) > MAX_LINE_BYTES and not line.endswith(b"\n"):
                    self._send(conn, Reply(Status.BAD_REQUEST, (f"line longer than {MAX_LINE_BYTES} bytes; closing",)),
                               session)
                    return
                if not line.endswith(b"\n"):  # the peer closed mid-line: nothing to answer
                    return
                reply = self._reply(line, session)
                if not self._send(conn, reply, session) or reply.close:
                    return
        finally:
            with self._count_lock:
                self._active -= 1

    def _reply(self, line: bytes, session: Session) -> Reply:
        try:
            req = parse_request(line)
        except ProtocolError as e:
            return Reply(e.status, (str(e),))
        if not session.authed and req.command not in OPEN_COMMANDS:
            return Reply(Status.UNAUTHORISED, ("send AUTH <token> first",))
        try:
            return self.handler(req, session)
        except ProtocolError as e:
            return Reply(e.status, (str(e),))
        except Exception as e:  # the service keeps serving; the robot program sees a status it can branch on
            log.warning("%s socket: %s failed: %s: %s", self.name, req.command, type(e).__name__, e)
            return Reply(Status.INTERNAL_ERROR, (f"{type(e).__name__}: {e}"[:200],))

    @staticmethod
    def _send(conn: socketserver.StreamRequestHandler, reply: Reply, session: Session) -> bool:
        try:
            conn.wfile.write(format_reply(reply, session.style))
            conn.wfile.flush()
            return True
        except OSError:
            return False
