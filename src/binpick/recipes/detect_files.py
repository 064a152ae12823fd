"""A recipe's perception on image files (``binpick detect``): frames → candidates, as JSON records and
overlay images.

Without a camera pose the base frame is the camera's turned upside down (:data:`T_VIEW`: the camera at
the origin looking straight down), so that "up" and "highest" keep their meaning; the records then give
camera-frame points only.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from binpick.cell.interface import Frame
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Perceive, StageContext

__all__ = ["T_VIEW", "detect_frame", "candidate_record", "overlay", "write_overlay"]

T_VIEW = np.diag([1.0, -1.0, -1.0, 1.0])
"""``T_base_camera`` of a camera at the base origin looking straight down (camera z = base −z)."""


def detect_frame(perceive: Perceive, frame: Frame) -> tuple[list[Candidate], float]:
    """The candidates ``perceive`` finds in ``frame`` (no cell: pure perception) and the milliseconds it took."""
    ctx = StageContext(None, AvoidList(AvoidConfig()))
    t0 = time.perf_counter()
    out = list(perceive.perceive([frame], ctx))
    return out, 1e3 * (time.perf_counter() - t0)


def candidate_record(c: Candidate, frame: Frame, with_base: bool) -> dict:
    """``{uv_px, point_camera_m, normal_camera, score, class[, point_base_m, normal_base]}`` of a candidate."""
    T_camera_base = invert_T(frame.T_base_camera)
    p_cam = np.asarray(c.extras.get("point_camera_m", transform_points(T_camera_base, c.point_base_m[None])[0]))
    n_cam = np.asarray(c.extras.get("normal_camera", T_camera_base[:3, :3] @ c.normal_base))
    uv = c.extras.get("uv_px")
    if uv is None:
        uv = project_points(p_cam[None], frame.intrinsics)[0]
    rec = {"uv_px": [round(float(uv[0]), 2), round(float(uv[1]), 2)],
           "point_camera_m": [round(float(v), 5) for v in p_cam],
           "normal_camera": [round(float(v), 5) for v in n_cam],
           "score": round(float(c.score), 4), "class": c.class_name}
    if with_base:
        rec["point_base_m"] = [round(float(v), 5) for v in c.point_base_m]
        rec["normal_base"] = [round(float(v), 5) for v in c.normal_base]
    return rec


def overlay(frame: Frame, candidates: list[Candidate], records: list[dict]) -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB: the colour image with each candidate's mask tinted and its pick point
    marked (the first, tried first, in green; the others in yellow) and numbered."""
    import cv2

    img = frame.rgb.copy()
    rng = np.random.default_rng(0)
    for c in candidates:
        if c.mask is not None and c.mask.shape == img.shape[:2]:
            colour = rng.integers(60, 255, 3)
            img[c.mask] = (0.55 * img[c.mask] + 0.45 * colour).astype(np.uint8)
    for i, r in enumerate(records):
        u, v = (int(round(x)) for x in r["uv_px"])
        colour = (0, 255, 0) if i == 0 else (255, 220, 0)
        cv2.circle(img, (u, v), 7, colour, 2)
        cv2.putText(img, str(i + 1), (u + 8, v - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    return img


def write_overlay(path: Path, image_rgb: np.ndarray) -> Path:
    """Write an RGB overlay as PNG, atomically."""
    import cv2

    from binpick.atomic_io import write_bytes_atomic

    ok, buf = cv2.imencode(".png", cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("PNG encoding failed")
    write_bytes_atomic(path, buf.tobytes())
    return path
