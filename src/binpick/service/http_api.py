"""The HTTP/JSON front end (FastAPI; its OpenAPI schema at ``/openapi.json``) and the operator dashboard
at ``/``.

Bounds: a request body over ``max_body_bytes`` gets 413 before it is read; a client over ``rate_per_s``
requests per second (a token bucket of ``rate_burst``) gets 429. With a token, every request without it
(``Authorization: Bearer <token>``, the ``X-Binpick-Token`` header, or ``?token=`` for a browser) gets 401.
"""

from __future__ import annotations

import hmac
from dataclasses import dataclass
import threading
import time
from typing import Annotated, Any

import cv2
import numpy as np
from fastapi import FastAPI, File, Form, HTTPException, Query, Request, UploadFile
from fastapi.responses import HTMLResponse, JSONResponse, Response
from pydantic import BaseModel, Field

from binpick.errors import BinpickError, CellError
from binpick.geometry.robot_pose import ROTATION_CONVENTIONS, robot_pose_from_T
from binpick.service.dashboard import dashboard_html
from binpick.service.uploads import frame_from_upload
from binpick.service.vision import VisionService

__all__ = ["HttpLimits", "create_app"]


@dataclass(frozen=True)
class HttpLimits:
    """Request bounds of the HTTP API."""

    max_body_bytes: int = 32 * 1024 * 1024
    rate_per_s: float = 200.0
    rate_burst: int = 400


class Outcome(BaseModel):
    ok: bool
    reason: Annotated[str, Field(max_length=200)] = ""


class LookOut(BaseModel):
    status: str
    code: int
    look_id: int
    message: str
    capture_ms: float
    perception_ms: float
    candidates: list[dict[str, Any]]


class PickOut(BaseModel):
    status: str
    code: int
    message: str = ""
    look_id: int | None = None
    index: int | None = None
    pick: list[float] | None = None
    approach: list[float] | None = None
    rotation: str = "axis_angle"
    candidate: dict[str, Any] | None = None


class _Bucket:
    def __init__(self, rate: float, burst: int) -> None:
        self.rate, self.burst = rate, burst
        self.state: dict[str, tuple[float, float]] = {}
        self.lock = threading.Lock()

    def take(self, key: str) -> bool:
        now = time.monotonic()
        with self.lock:
            tokens, last = self.state.get(key, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + (now - last) * self.rate)
            ok = tokens >= 1.0
            self.state[key] = (tokens - 1.0 if ok else tokens, now)
            if len(self.state) > 10_000:
                self.state.clear()
            return ok


def _look_out(svc: VisionService, r) -> LookOut:
    return LookOut(status=r.status.name.lower(), code=int(r.status), look_id=r.look_id, message=r.message,
                   capture_ms=round(r.capture_ms, 3), perception_ms=round(r.perception_ms, 3),
                   candidates=list(svc.records) if r.look_id == svc.look_id else [])


def _png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    return buf.tobytes() if ok else b""


def create_app(svc: VisionService, token: str | None = None, limits: HttpLimits = HttpLimits(),
               robot_status: Any = None) -> FastAPI:
    """The HTTP API over ``svc``; ``robot_status`` is a ``() → dict`` the dashboard shows (the twin's arm)."""
    app = FastAPI(title="binpick vision service", version="1", summary="Detection, next pick, outcomes, "
                  "snapshots and statistics of a bin-picking cell.")
    bucket = _Bucket(limits.rate_per_s, limits.rate_burst)

    @app.middleware("http")
    async def _guard(request: Request, call_next):
        if token is not None:
            given = request.headers.get("x-binpick-token") or request.query_params.get("token") or ""
            auth = request.headers.get("authorization", "")
            if auth.lower().startswith("bearer "):
                given = auth[7:].strip()
            if not hmac.compare_digest(given.encode(), token.encode()):
                return JSONResponse({"detail": "a token is required: Authorization: Bearer <token>"}, 401)
        if not bucket.take(request.client.host if request.client else "?"):
            return JSONResponse({"detail": f"more than {limits.rate_per_s:g} requests per second"}, 429)
        size = request.headers.get("content-length")
        if size is not None:
            try:
                too_big = int(size) > limits.max_body_bytes
            except ValueError:
                return JSONResponse({"detail": "Content-Length is not a number"}, 400)
            if too_big:
                return JSONResponse({"detail": f"request body over {limits.max_body_bytes} bytes"}, 413)
        elif request.method in ("POST", "PUT") and request.headers.get("transfer-encoding"):
            return JSONResponse({"detail": "send a Content-Length (chunked bodies are not taken)"}, 411)
        return await call_next(request)

    @app.exception_handler(BinpickError)
    async def _binpick_error(_request: Request, e: BinpickError):
        return JSONResponse({"detail": str(e)}, 400)

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def dashboard() -> str:
        return dashboard_html(svc.recipe)

    @app.get("/health")
    def health() -> dict[str, Any]:
        s = svc.status()
        return {"status": "ok", "recipe": s["recipe"], "uptime_s": s["uptime_s"], "has_cell": s["has_cell"]}

    @app.get("/cameras")
    def cameras() -> dict[str, Any]:
        d = svc.description
        if d is None:
            return {"cameras": []}
        return {"cameras": [{"name": c.name, "mount": c.mount, "has_depth": c.has_depth,
                             "width": c.intrinsics.width, "height": c.intrinsics.height,
                             "K": np.asarray(c.intrinsics.K).round(4).tolist(), "dist": list(c.intrinsics.dist),
                             "T_mount_camera": np.asarray(c.T_mount_camera).round(6).tolist()} for c in d.cameras],
                "active": svc.cfg.camera}

    @app.get("/capture", responses={200: {"content": {"image/png": {}}}}, response_class=Response)
    def capture() -> Response:
        """A colour frame of the service's camera now, as PNG (no detection)."""
        if svc.cell is None:
            raise HTTPException(409, "no camera: the service runs on uploads")
        with svc.lock:
            try:
                frame = svc.cell.capture(svc.cfg.camera)
            except CellError as e:
                raise HTTPException(503, f"capture failed: {e}") from None
        return Response(_png(frame.rgb), media_type="image/png")

    @app.post("/detect", response_model=LookOut)
    def detect(rgb: Annotated[UploadFile | None, File(description="colour image (PNG/JPEG)")] = None,
               depth: Annotated[UploadFile | None, File(description="depth: .npy metres or 16-bit PNG")] = None,
               camera: Annotated[UploadFile | None, File(description="OpenCV camera YAML")] = None,
               pose: Annotated[UploadFile | None, File(description="T_base_camera YAML")] = None,
               depth_scale: Annotated[float | None, Form(gt=0, le=1)] = None) -> LookOut:
        """Detect on an uploaded image, or (no ``rgb``) capture from the service's camera, as ``LOOK``."""
        if rgb is None:
            if depth is not None:
                raise HTTPException(422, "a depth upload needs its colour image as 'rgb'")
            return _look_out(svc, svc.look())
        frame = frame_from_upload(rgb.file.read(), rgb.filename, None if depth is None else depth.file.read(),
                                  None if depth is None else depth.filename, depth_scale,
                                  None if camera is None else camera.file.read(),
                                  None if pose is None else pose.file.read(), svc.description, svc.cfg.camera)
        return _look_out(svc, svc.detect(frame))

    @app.post("/next", response_model=PickOut)
    def next_pick(rotation: Annotated[str, Query(pattern="^(" + "|".join(ROTATION_CONVENTIONS) + ")$")] = "axis_angle"
                  ) -> PickOut:
        """The next pick of the current look: pick and stand-off poses, millimetres and ``rotation``."""
        status, h, why = svc.next()
        if h is None:
            return PickOut(status=status.name.lower(), code=int(status), message=why, rotation=rotation)
        return PickOut(status=status.name.lower(), code=int(status), look_id=h.look_id, index=h.index,
                       pick=[round(float(v), 4) for v in robot_pose_from_T(h.T_pick, rotation)],
                       approach=[round(float(v), 4) for v in robot_pose_from_T(h.T_approach, rotation)],
                       rotation=rotation, candidate=h.record)

    @app.post("/outcome")
    def outcome(body: Outcome) -> dict[str, Any]:
        """The robot's report on the last pick handed out."""
        status, reason = svc.result(body.ok, body.reason)
        return {"status": status.name.lower(), "code": int(status), "reason": reason}

    @app.get("/snapshot", responses={200: {"content": {"image/png": {}}}, 404: {}}, response_class=Response)
    def snapshot() -> Response:
        """The last look's frame with its candidates drawn, as PNG."""
        img = svc.overlay_rgb()
        if img is None:
            raise HTTPException(404, "no look yet")
        return Response(_png(img), media_type="image/png")

    @app.get("/statistics")
    def statistics() -> dict[str, Any]:
        return svc.statistics()

    @app.get("/history")
    def history() -> dict[str, Any]:
        return {"cycles": svc.history()}

    @app.get("/status")
    def status() -> dict[str, Any]:
        robot = None
        if robot_status is not None:
            try:
                robot = robot_status()
            except CellError as e:
                robot = {"error": str(e)}
        return {"vision": svc.status(), "robot": robot}

    return app
