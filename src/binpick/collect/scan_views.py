"""Scan views over cluttered bins (seed 001 §4.1, §4.3): what the occlusion pairs and detector samples share.

A scene is a fresh, seeded bin; the ``wrist_center`` camera is posed by the
stager (no simulated move) at a drawn reachable view looking down on it; the
label source's visibility gives each part's visible share and occluders, and
its instance render the detections' boxes.

Frames and units: base frame, metres; pixel boxes ``(x, y, w, h)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame
from binpick.collect.pose_config import CAMERA
from binpick.collect.pose_views import mask_box, pose_camera, tool_camera, view_rotation
from binpick.collect.workcell import Workcell
from binpick.errors import CellError
from binpick.geometry.transforms import make_T
from binpick.perception.pose_estimate import square_box

__all__ = ["ScanShot", "detected_boxes", "scan_camera_pose", "scan_scene", "scene_seed"]


def scan_camera_pose(bin_region: BinRegion, rng: np.random.Generator, height_m: tuple[float, float],
                     max_tilt_deg: float, half_range_m: tuple[float, float]) -> np.ndarray:
    """A drawn scan view ``T_base_camera``: looking down (tilted up to ``max_tilt_deg``, any roll) at a point
    on the bin floor near its centre, from ``height_m`` above the floor."""
    b = bin_region
    aim = np.array([b.center_xy_m[0] + rng.uniform(-half_range_m[0], half_range_m[0]),
                    b.center_xy_m[1] + rng.uniform(-half_range_m[1], half_range_m[1]), b.floor_z_m])
    tilt = np.arccos(rng.uniform(np.cos(np.radians(max_tilt_deg)), 1.0))
    R = view_rotation(np.array([0.0, 0.0, 1.0]), tilt, rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi))
    h = rng.uniform(*height_m)
    return make_T(R, aim - R[:, 2] * (h / max(-R[2, 2], 1e-6)))


def scene_seed(cfg_seed: int, stream: int, k: int) -> int:
    """The bin seed of scene ``k``: far from the episode seeds (0, 1, …) a run or a bench picks."""
    return 10_000_000 + int(np.random.SeedSequence([cfg_seed, stream, k]).generate_state(1)[0] % 1_000_000_000)


@dataclass(frozen=True, eq=False)
class ScanShot:
    """One scan view: the frame, each part's visibility (by id) and the ``(H, W)`` instance image."""

    frame: Frame
    visibility: dict
    instances: np.ndarray


def scan_scene(workcell: Workcell, seed: int, n_parts: int, cfg_seed: int, stream: int, k: int, light: str,
               height: tuple[float, float], tilt_deg: float, half_range: tuple[float, float]) -> ScanShot:
    """Stage bin ``seed`` of ``n_parts`` parts under ``light``, put the camera at a drawn reachable scan view
    and shoot it (the noise restarted at ``seed``)."""
    cell, stager, labels = workcell.cell, workcell.stager, workcell.labels
    stager.new_bin(seed, n_parts)
    stager.set_light(light, [cfg_seed, stream, k, 1])
    rng = np.random.default_rng(np.random.SeedSequence([cfg_seed, stream, k, 2]))
    _, T_tool_camera = tool_camera(cell, CAMERA)
    bin_region = cell.describe().bin
    for _ in range(100):
        if pose_camera(stager, scan_camera_pose(bin_region, rng, height, tilt_deg, half_range), T_tool_camera):
            break
    else:
        raise CellError(f"no reachable scan view for scene {k}: lower camera_height_m or max_tilt_deg")
    stager.reseed_noise(seed)
    frame = cell.capture(CAMERA)
    return ScanShot(frame, labels.visibility(CAMERA), labels.instances(CAMERA))


def detected_boxes(ids: np.ndarray, vis: dict, min_fraction: float, margin: int,
                   scale: float) -> dict[int, np.ndarray]:
    """Square boxes (``scale`` × the visible mask's larger side) of parts at least ``min_fraction`` visible
    whose visible mask (in the instance image ``ids``) lies ``margin`` px inside the image."""
    H, W = ids.shape
    out: dict[int, np.ndarray] = {}
    for pid, v in sorted(vis.items()):
        if not v.unoccluded_px or v.visible_fraction < min_fraction:
            continue
        box = mask_box(ids == pid)
        if box is None:
            continue
        x, y, w, h = box
        if x < margin or y < margin or x + w > W - margin or y + h > H - margin:
            continue
        out[pid] = square_box(box, scale)
    return out
