"""The HTTP API: tokens, bounds, uploads, and Schemathesis driving it from its own OpenAPI schema."""

import io

import numpy as np
import pytest
from fastapi.testclient import TestClient
from typer.testing import CliRunner

from binpick.cli.main import app as cli_app
from binpick.errors import ConfigError
from binpick.service.http_api import HttpLimits, create_app
from binpick.service.server import ServeOptions, check_exposure, start_service


def _camera_yaml() -> bytes:
    from binpick.cell.camera_files import intrinsics_yaml
    from binpick.geometry.camera import CameraIntrinsics

    return intrinsics_yaml(CameraIntrinsics(160, 120, 150.0, 150.0, 80.0, 60.0)).encode()


def _rgbd() -> tuple[bytes, bytes]:
    """A synthetic top view: a floor 1 m away and a 40 × 30 px box 5 cm above it."""
    import cv2

    depth = np.full((120, 160), 1.0, np.float32)
    depth[40:70, 50:90] = 0.95
    rgb = np.full((120, 160, 3), 90, np.uint8)
    rgb[40:70, 50:90] = 200
    buf = io.BytesIO()
    np.save(buf, depth, allow_pickle=False)
    return cv2.imencode(".png", rgb)[1].tobytes(), buf.getvalue()


def test_loopback_only_without_a_token():
    check_exposure("127.0.0.1", None)
    check_exposure("::1", None)
    with pytest.raises(ConfigError, match="without a token"):
        check_exposure("0.0.0.0", None)
    check_exposure("0.0.0.0", "t0ken")
    r = CliRunner().invoke(cli_app, ["serve", "--host", "0.0.0.0"])
    assert r.exit_code == 2 and "refuses to listen on 0.0.0.0 without a token" in r.output


def test_off_loopback_with_token_401_without_it(upload_service):
    import httpx

    running = start_service(upload_service, ServeOptions(host="0.0.0.0", http_port=0, robot_port=0, token="t0ken"))
    try:
        url = f"http://127.0.0.1:{running.http_port}"
        assert httpx.get(f"{url}/health").status_code == 401
        assert httpx.get(f"{url}/health", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert httpx.get(f"{url}/health", headers={"Authorization": "Bearer t0ken"}).status_code == 200
        assert httpx.get(f"{url}/statistics?token=t0ken").status_code == 200
        assert httpx.post(f"{url}/outcome", json={"ok": True}).status_code == 401
    finally:
        running.stop()


def test_upload_detect_next_outcome(upload_service):
    client = TestClient(create_app(upload_service))
    rgb, depth = _rgbd()
    r = client.post("/detect", files={"rgb": ("a.png", rgb), "depth": ("a.npy", depth), "camera": ("c.yaml", _camera_yaml())})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["status"] == "object_found" and doc["candidates"]
    c = doc["candidates"][0]
    assert 50 <= c["uv_px"][0] <= 90 and 40 <= c["uv_px"][1] <= 70  # on the box
    assert abs(c["point_camera_m"][2] - 0.95) < 0.01
    nxt = client.post("/next?rotation=quaternion").json()
    assert nxt["status"] == "object_found" and len(nxt["pick"]) == 7 and len(nxt["approach"]) == 7
    assert client.post("/outcome", json={"ok": False, "reason": "no_seal"}).json()["code"] == 0
    assert client.post("/outcome", json={"ok": True}).json()["status"] == "not_ready"
    assert client.get("/snapshot").headers["content-type"] == "image/png"
    s = client.get("/status").json()["vision"]
    assert s["failed"] == 1 and s["avoided_spots"] == 1


def test_bad_uploads_one_line_400(upload_service):
    client = TestClient(create_app(upload_service))
    rgb, depth = _rgbd()
    r = client.post("/detect", files={"rgb": ("a.png", b"\x89PNG\r\n\x1a\n garbage")})
    assert r.status_code == 400 and "\n" not in r.json()["detail"]
    r = client.post("/detect", files={"rgb": ("a.png", rgb)})  # no camera file and no cell
    assert r.status_code == 400 and "camera" in r.json()["detail"]
    r = client.post("/detect", files={"rgb": ("a.png", rgb), "camera": ("c.yaml", b"not: [yaml")})
    assert r.status_code == 400
    r = client.post("/detect", files={"rgb": ("a.png", rgb), "depth": ("d.npy", b"\x93NUMPY broken"),
                                      "camera": ("c.yaml", _camera_yaml())})
    assert r.status_code == 400 and "d" in r.json()["detail"]


def test_body_size_and_rate_bounded(upload_service):
    client = TestClient(create_app(upload_service, limits=HttpLimits(max_body_bytes=1000, rate_per_s=1, rate_burst=5)))
    r = client.post("/detect", files={"rgb": ("a.png", b"0" * 5000)})
    assert r.status_code == 413
    codes = [client.get("/health").status_code for _ in range(10)]
    assert 429 in codes and codes[0] == 200


def test_schemathesis_finds_no_server_error(upload_service):
    import schemathesis
    from hypothesis import HealthCheck, given, settings

    app = create_app(upload_service)
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    tried, bad = [0], []
    for result in schema.get_all_operations():
        op = result.ok()

        @given(op.as_strategy())
        @settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck), database=None,
                  derandomize=True)
        def run(case) -> None:
            tried[0] += 1
            response = case.call()
            if response.status_code >= 500:
                bad.append(f"{case.method} {case.path} → {response.status_code}")

        run()
    assert tried[0] >= 20 and not bad, bad
    assert TestClient(app).get("/health").status_code == 200
