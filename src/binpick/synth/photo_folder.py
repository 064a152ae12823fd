"""Read a photo folder (``binpick photos`` or a user's own) into synthesis inputs.

Layout read (see ``binpick.cell.sim.photo_session``)::

    backgrounds/<camera>/<light>.png
    parts/<part>/<camera>_<light>.png     the part alone, shot from the background's pose
    manifest.json                         optional: plane_distance_m per camera

Level 1 uses the ``overhead`` camera; level 2 the ``wrist_left`` camera. Each part is
cut out of its first photo (by light name) against the background of the same
camera and light (ROI extraction). Metric sizes come from the calibration's
focal length and the plane distance; without a calibration (``--no-distortion``)
a nominal 1 mm per pixel is used — harmless, since η only needs the ratio of
part to background, both measured with the same scale.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.errors import DatasetError
from binpick.geometry.camera import CameraIntrinsics
from binpick.synth.inputs import PartSpec
from binpick.synth.roi import extract_roi

# Level 2 pastes on the left camera's background only, so the defaults give the paper's
# 600 images; the pair's cameras are alike (the right one sees the scene mirrored about the rod).
LEVEL_CAMERAS = {1: ("overhead", ("overhead",)), 2: ("wrist_left", ("wrist_left",))}
NOMINAL_M_PER_PX = 0.001


@dataclass(frozen=True)
class SynthInputs:
    camera: str  # camera whose photos the parts were cut from
    backgrounds: tuple[Path, ...]
    parts: tuple[PartSpec, ...]
    view_size_m: tuple[float, float]
    class_names: dict[int, str]


def load_photo_folder(photos: Path, level: int, calibration: CameraIntrinsics | None) -> SynthInputs:
    """Backgrounds, cut-outs with metric sizes, and the view size for synthesis ``level``."""
    if level not in LEVEL_CAMERAS:
        raise DatasetError(f"level {level} is not 1 (overhead coordinates) or 2 (wrist masks)")
    photos = Path(photos)
    cut_camera, bg_cameras = LEVEL_CAMERAS[level]
    backgrounds = tuple(p for cam in bg_cameras for p in sorted((photos / "backgrounds" / cam).glob("*.png")))
    if not backgrounds:
        raise DatasetError(f"no backgrounds under {photos}/backgrounds/{cut_camera}/; shoot them with "
                           "`binpick photos --out {photos}` or add <light>.png files there")
    first = cv2.imread(str(backgrounds[0]))
    if first is None:
        raise DatasetError(f"background {backgrounds[0]} is unreadable; replace it or delete it")
    h, w = first.shape[:2]
    m_per_px = _metres_per_pixel(photos, cut_camera, calibration)
    part_dirs = sorted(d for d in (photos / "parts").glob("*") if d.is_dir())
    parts, names = [], {}
    for class_id, d in enumerate(part_dirs, start=1):
        shot = next(iter(sorted(d.glob(f"{cut_camera}_*.png"))), None)
        if shot is None:
            raise DatasetError(f"no {cut_camera}_<light>.png photo in {d}; shoot one from the background's pose")
        light = shot.stem[len(cut_camera) + 1 :]
        bg = photos / "backgrounds" / cut_camera / f"{light}.png"
        rgba = extract_roi(_read_rgb(shot), _read_rgb(bg))
        parts.append(PartSpec(rgba, class_id, (rgba.shape[1] * m_per_px[0], rgba.shape[0] * m_per_px[1]), d.name))
        names[class_id] = d.name
    if not parts:
        raise DatasetError(f"no part photos under {photos}/parts/<part>/; shoot them with `binpick photos`")
    return SynthInputs(cut_camera, backgrounds, tuple(parts), (w * m_per_px[0], h * m_per_px[1]), names)


def _metres_per_pixel(photos: Path, camera: str, calibration: CameraIntrinsics | None) -> tuple[float, float]:
    if calibration is None:
        return NOMINAL_M_PER_PX, NOMINAL_M_PER_PX
    manifest = photos / "manifest.json"
    try:
        distance = float(json.loads(manifest.read_text())["plane_distance_m"][camera])
    except (OSError, KeyError, ValueError):
        raise DatasetError(f"{manifest} does not give plane_distance_m.{camera} (camera to working plane, "
                           "metres); add it") from None
    return distance / calibration.fx, distance / calibration.fy


def _read_rgb(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DatasetError(f"photo {path} is unreadable; reshoot it")
    return img[..., ::-1].copy()
