"""Read a photo folder (``binpick photos`` or a user's own) into synthesis inputs.

Layout read (see ``binpick.cell.sim.photo_session``)::

    backgrounds/<camera>/<light>.png
    parts/<part>/<camera>_<light>.png     the part alone, shot from the background's pose
    interferents/<name>/<camera>_<light>.png
                                          optional: a non-target object alone, likewise
    manifest.json                         optional: plane_distance_m per camera

Level 1 uses the ``overhead`` camera; level 2 the ``wrist_left`` camera. Each part
(and interferent) is cut out of its photo against the background of the same
camera and light (ROI extraction): the photo under the variant's light where
there is one (B: weak), else ``strong``, else the first by name. A dataset
variant (A–D, :mod:`binpick.synth.variants`) picks the backgrounds and whether
the interferents are used; a folder without ``interferents/`` still makes
variant D, with stains only and a warning. Metric sizes come from the calibration's
focal length and the plane distance; without a calibration (``no_distortion``)
a nominal 1 mm per pixel is used — harmless, since η only needs the ratio of
part to background, both measured with the same scale.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick.errors import DatasetError, ImageError
from binpick.geometry.camera import CameraIntrinsics
from binpick.synth.config import variant_config
from binpick.synth.inputs import InterferentSpec, PartSpec, load_cutouts
from binpick.synth.roi import cutout_from_mask, extract_roi, segment_part
from binpick.synth.variants import get_variant, select_backgrounds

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
    interferents: tuple[InterferentSpec, ...] = ()
    variant: str | None = None  # None: every background, every interferent found
    warnings: tuple[str, ...] = ()

    def config(self, level: int, **overrides):
        """The variant's :class:`~binpick.synth.config.SynthConfig` for these inputs (needs ``variant``)."""
        if self.variant is None:
            raise DatasetError("these inputs were loaded without a dataset variant: pass variant='A'…'D'")
        return variant_config(self.variant, level, has_interferents=bool(self.interferents), **overrides)

    def variant_info(self) -> dict | None:
        """What goes into the dataset manifest's ``variant`` entry."""
        if self.variant is None:
            return None
        v = get_variant(self.variant)
        return {**v.to_dict(), "camera": self.camera, "backgrounds_used": [p.name for p in self.backgrounds],
                "interferents_used": [s.name for s in self.interferents],
                "interferents_available": bool(self.interferents) or not v.wants_interferents}


def load_photo_folder(photos: Path, level: int, calibration: CameraIntrinsics | None,
                      variant: str | None = None, all_part_lights: bool = False) -> SynthInputs:
    """Backgrounds, cut-outs with metric sizes, and the view size for synthesis ``level``.

    ``variant`` (``"A"``–``"D"``) selects backgrounds and interferents as the
    paper's datasets; None takes every background and interferent in the folder.
    """
    if level not in LEVEL_CAMERAS:
        raise DatasetError(f"level {level} is not 1 (overhead coordinates) or 2 (wrist masks)")
    v = get_variant(variant) if variant is not None else None
    photos = Path(photos)
    cut_camera, bg_cameras = LEVEL_CAMERAS[level]
    backgrounds = tuple(p for cam in bg_cameras for p in sorted((photos / "backgrounds" / cam).glob("*.png")))
    if not backgrounds:
        raise DatasetError(f"no backgrounds under {photos}/backgrounds/{cut_camera}/; shoot the photo folder "
                           "there or add <light>.png files", step="photograph", inputs={"out": photos})
    warnings: list[str] = []
    if v is not None:
        backgrounds, warnings = select_backgrounds(backgrounds, v)
    prefer = (v.backgrounds,) if v is not None and v.backgrounds != "varied" else ()
    first = cv2.imread(str(backgrounds[0]))
    if first is None:
        raise DatasetError(f"background {backgrounds[0]} is unreadable; replace it or delete it")
    h, w = first.shape[:2]
    m_per_px = _metres_per_pixel(photos, cut_camera, calibration)
    part_dirs = sorted(d for d in (photos / "parts").glob("*") if d.is_dir())
    parts, names = [], {}
    for class_id, d in enumerate(part_dirs, start=1):
        shot = _pick_shot(d, cut_camera, prefer)
        if shot is None:
            raise DatasetError(f"no {cut_camera}_<light>.png photo in {d}; shoot one from the background's pose")
        # Further photos of the same part lying on other faces (parts/<part>/pose*/): one more
        # cut-out each, with the same class. ``all_part_lights`` takes the part under every light it
        # was shot in as well: a part lit like a bright photo looks wrong on a dark bin.
        folders = [d, *sorted(p for p in d.glob("pose*") if p.is_dir())]
        if all_part_lights:
            shots = [s for f in folders for s in sorted(f.glob(f"{cut_camera}_*.png"))]
        else:
            shots = [s for s in (_pick_shot(f, cut_camera, prefer) for f in folders) if s]
        shots = [shot, *[s for s in shots if s != shot]]
        for k, photo in enumerate(shots):
            best_lit = _pick_shot(photo.parent, cut_camera, ("strong",)) if all_part_lights else None
            rgba = _cut(photos, photo, cut_camera, None if best_lit in (None, photo) else best_lit)
            parts.append(PartSpec(rgba, class_id, (rgba.shape[1] * m_per_px[0], rgba.shape[0] * m_per_px[1]),
                                  d.name if k == 0 else f"{d.name}/{photo.relative_to(d).with_suffix('')}"))
        names[class_id] = d.name
    if not parts:
        raise DatasetError(f"no part photos under {photos}/parts/<part>/; shoot the photo folder there",
                           step="photograph", inputs={"out": photos})
    interferents: list[InterferentSpec] = []
    if v is None or v.wants_interferents:
        interferents, skipped = _load_interferents(photos, cut_camera, prefer, m_per_px)
        warnings += skipped
        if v is not None and not interferents:
            warnings.append(f"variant {v.name}: no interferent photos under {photos}/interferents/<name>/"
                            f"{cut_camera}_<light>.png; the dataset has stains only (no non-target cut-outs)")
    return SynthInputs(cut_camera, backgrounds, tuple(parts), (w * m_per_px[0], h * m_per_px[1]), names,
                       tuple(interferents), None if v is None else v.name, tuple(warnings))


def _rgba(spec: PartSpec) -> np.ndarray:
    """The cut-out, checked and decoded by the synthesis loader (RGB premultiplied by alpha: the silhouette
    and the colour's chromaticity are the same)."""
    return load_cutouts([spec])[0].premul


def part_silhouette_areas_m2(inputs: SynthInputs) -> tuple[float, ...]:
    """Area of every part cut-out's silhouette (alpha > 0), square metres, in the order of ``inputs.parts``.

    What a part looks like in size from above, whatever face it lies on: the first level's fine step
    accepts only silhouettes of about these areas.
    """
    areas = []
    for spec in inputs.parts:
        rgba = _rgba(spec)
        h, w = rgba.shape[:2]
        areas.append(float((rgba[..., 3] > 0).sum()) * (spec.size_m[0] / w) * (spec.size_m[1] / h))
    return tuple(areas)


def part_mask(spec: PartSpec) -> np.ndarray:
    """``(H, W)`` bool silhouette (alpha > 0) of a part cut-out."""
    return _rgba(spec)[..., 3] > 0


def part_pixels(inputs: SynthInputs) -> np.ndarray:
    """``(N, 3)`` uint8 RGB of every part cut-out's silhouette (alpha > 0), all poses together."""
    return np.concatenate([(rgba := _rgba(spec))[rgba[..., 3] > 0][:, :3] for spec in inputs.parts])


def _pick_shot(folder: Path, camera: str, prefer: tuple[str, ...]) -> Path | None:
    """The photo of ``camera`` in ``folder`` under the first preferred light, else strong, else the first."""
    shots = sorted(folder.glob(f"{camera}_*.png"))
    by_light = {s.stem[len(camera) + 1 :]: s for s in shots}
    for light in (*prefer, "strong"):
        if light in by_light:
            return by_light[light]
    return shots[0] if shots else None


def _cut(photos: Path, shot: Path, camera: str, mask_from: Path | None = None) -> np.ndarray:
    """The part cut out of ``shot``; with ``mask_from``, its mask comes from that photo of the same scene
    (a part in weak light barely differs from its background, the same part in strong light does)."""
    source = mask_from or shot
    light = source.stem[len(camera) + 1 :]
    bg = photos / "backgrounds" / camera / f"{light}.png"
    if not bg.is_file():
        raise DatasetError(f"{source} has no matching background {bg}: shoot the empty bin under the {light!r} "
                           "light from the same pose")
    if mask_from is None:
        return extract_roi(_read_rgb(shot), _read_rgb(bg))
    mask = segment_part(_read_rgb(source), _read_rgb(bg))
    return cutout_from_mask(_read_rgb(shot), mask)


def _load_interferents(photos: Path, camera: str, prefer: tuple[str, ...],
                       m_per_px: tuple[float, float]) -> tuple[list[InterferentSpec], list[str]]:
    """Cut-outs of ``interferents/<name>/``; a photo that cannot be cut out is skipped with a warning."""
    specs, warnings = [], []
    for d in sorted(d for d in (photos / "interferents").glob("*") if d.is_dir()):
        shot = _pick_shot(d, camera, prefer)
        if shot is None:
            continue  # shot from another camera only
        try:
            rgba = _cut(photos, shot, camera)
        except (ImageError, DatasetError) as e:
            warnings.append(f"interferent {d.name} skipped: {e}")
            continue
        specs.append(InterferentSpec(rgba, (rgba.shape[1] * m_per_px[0], rgba.shape[0] * m_per_px[1]), d.name))
    return specs, warnings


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
