"""One process, both front ends: the robot socket, the HTTP API (uvicorn in a thread) and, for the twin,
the robot-side socket. :func:`start_service` starts them and returns a handle that stops them.

Loopback by default; bound to any other address it refuses to start without a token.
"""

from __future__ import annotations

import ipaddress
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from binpick.cell.interface import Cell
from binpick.errors import ConfigError
from binpick.service.http_api import HttpLimits, create_app
from binpick.service.robot_commands import vision_handler
from binpick.service.robot_socket import LineServer
from binpick.service.twin import twin_handler
from binpick.service.vision import VisionService

__all__ = ["ServeOptions", "RunningService", "start_service", "is_loopback", "check_exposure"]


@dataclass(frozen=True)
class ServeOptions:
    """Where the front ends listen (port 0: a free port) and the HTTP bounds."""

    host: str = "127.0.0.1"
    http_port: int = 8080
    robot_port: int = 5001
    twin_port: int = 5002
    token: str | None = None
    limits: HttpLimits = HttpLimits()


def is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_exposure(host: str, token: str | None) -> None:
    """ConfigError when the service would listen beyond loopback without a token."""
    if not is_loopback(host) and not token:
        raise ConfigError(f"the service refuses to listen on {host} without a token: anyone on the network could "
                          "drive the cell; give a token, or listen on 127.0.0.1")


class RunningService:
    """The started front ends: their ports, and :meth:`stop`."""

    def __init__(self, svc: VisionService, robot: LineServer, twin: LineServer | None, http, http_thread,
                 host: str) -> None:
        self.svc, self.robot, self.twin, self._http, self._thread, self.host = svc, robot, twin, http, http_thread, host

    @property
    def robot_port(self) -> int:
        return self.robot.port

    @property
    def twin_port(self) -> int | None:
        return None if self.twin is None else self.twin.port

    @property
    def http_port(self) -> int:
        return int(self._http.servers[0].sockets[0].getsockname()[1])

    @property
    def url(self) -> str:
        host = self.host if ":" not in self.host else f"[{self.host}]"
        return f"http://{host}:{self.http_port}"

    def stop(self) -> None:
        self._http.should_exit = True
        self._thread.join(timeout=10)
        self.robot.stop()
        if self.twin is not None:
            self.twin.stop()

    def wait(self) -> None:
        """Block until the HTTP server stops (Ctrl-C)."""
        self._thread.join()


def _robot_status(cell: Cell) -> Callable[[], dict]:
    def status() -> dict:
        T = cell.tool_pose()
        return {"tool_xyz_mm": [round(1e3 * float(v), 1) for v in T[:3, 3]],
                "tool": cell.tool_kind, **({"sealed": bool(cell.vacuum_sealed())} if cell.tool_kind == "suction" else {})}
    return status


def start_service(svc: VisionService, opts: ServeOptions, twin_cell: Cell | None = None) -> RunningService:
    """Start the robot socket, the HTTP API and (with ``twin_cell``) the twin's robot-side socket."""
    import uvicorn

    check_exposure(opts.host, opts.token)
    robot = LineServer(opts.host, opts.robot_port, vision_handler(svc), opts.token, "robot").start()
    twin = None
    if twin_cell is not None:
        twin = LineServer(opts.host, opts.twin_port, twin_handler(twin_cell, svc.lock), opts.token, "twin").start()
    status_cell = twin_cell if twin_cell is not None else svc.cell
    app = create_app(svc, opts.token, opts.limits, None if status_cell is None else _robot_status(status_cell))
    config = uvicorn.Config(app, host=opts.host, port=opts.http_port, log_level="warning", access_log=False,
                            lifespan="off", limit_concurrency=64, timeout_keep_alive=30)
    server = uvicorn.Server(config)
    server.install_signal_handlers = lambda: None  # type: ignore[method-assign]  # the main thread owns signals
    thread = threading.Thread(target=server.run, name="http", daemon=True)
    thread.start()
    t0 = time.monotonic()
    while not server.started:
        if not thread.is_alive() or time.monotonic() - t0 > 20:
            robot.stop()
            if twin is not None:
                twin.stop()
            raise ConfigError(f"the HTTP API could not listen on {opts.host}:{opts.http_port}; choose another port")
        time.sleep(0.02)
    return RunningService(svc, robot, twin, server, thread, opts.host)
