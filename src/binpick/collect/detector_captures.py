"""Seed 001's HOG detector samples gathered in the cell (§4.1): positives, part-free negatives, test scenes.

Positives are ``patch_px`` squares cut from the truth boxes of well-visible
parts in cluttered bins (scan views: :mod:`binpick.collect.scan_views`);
negatives are the same views with every part taken out of the bin (the
stager's :meth:`~binpick.collect.stager.Stager.remove_part`: the background is
exactly what was behind them); the scene frames and their truth boxes score a
detector's precision and recall on held-out scenes.

Layout::

    positives/sSSSSS_PP.png   positive patches
    negatives/SSSSSS.png      the scene's view, part-free
    scenes/SSSSSS.png         the frame
    scenes/SSSSSS.json        its truth boxes; written last (resume marker)
    manifest.json, fingerprint.json
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick import __version__
from binpick.atomic_io import write_json_atomic, write_png_atomic
from binpick.collect.pose_config import CAMERA
from binpick.collect.records import (
    Progress,
    Say,
    cell_record,
    check_lights,
    check_range,
    claim_folder,
    fingerprint,
    rounded,
)
from binpick.collect.scan_views import detected_boxes, scan_scene, scene_seed
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError
from binpick.perception.pose_estimate import crop_box_patch

__all__ = ["FORMAT_DETECTOR", "DetectorCaptureConfig", "DetectorSamples", "capture_detector_samples",
           "load_detector_samples"]

FORMAT_DETECTOR = "binpick-hog-samples/1"
_HOG_STREAM = 0x686F6773  # "hogs"


@dataclass(frozen=True)
class DetectorCaptureConfig:
    """How the HOG detector's samples are gathered (thesis §4.1: 53 positive, 1,005 negative images).

    Attributes:
        n_scenes: cluttered bins, one scan view each; each gives positives, one negative image (the
            same view with the parts taken out) and a scene frame with its truth boxes.
        n_parts: parts per bin, drawn uniformly (inclusive).
        camera_height_m, max_tilt_deg, view_half_range_m: the views: from the scan's height down to the
            aligned view's (the controller's ``delta_m``, 0.3 m), tilted as far as the aligned views of
            inclined parts are; the detector must find the part in every view the controller takes.
        positive_min_visible_fraction: parts at least this visible give positives.
        truth_min_visible_fraction: parts at least this visible count as ground truth of a scene
            (what a detector should find; for precision/recall).
        edge_margin_px: boxes must lie this far inside the image.
        box_scale: square box side over the larger side of the visible mask's bounding box.
        patch_px: positive patch side (the HOG window, 64).
        lights: cycled over the scenes (the stager's light presets, checked when capturing).
        seed: every draw derives from it.
    """

    n_scenes: int = 40
    n_parts: tuple[int, int] = (6, 20)
    camera_height_m: tuple[float, float] = (0.3, 0.65)
    max_tilt_deg: float = 30.0
    view_half_range_m: tuple[float, float] = (0.1, 0.07)
    positive_min_visible_fraction: float = 0.95
    truth_min_visible_fraction: float = 0.6
    edge_margin_px: int = 2
    box_scale: float = 1.1
    patch_px: int = 64
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_scenes < 1 or self.patch_px < 8:
            raise ConfigError(f"n_scenes must be >= 1 and patch_px >= 8, got {self.n_scenes}, {self.patch_px}")
        check_range("n_parts", self.n_parts, 1, 60)
        check_range("camera_height_m", self.camera_height_m, 0.25, 1.2)
        if not 0.0 <= self.max_tilt_deg < 60.0:
            raise ConfigError(f"max_tilt_deg must be in [0, 60), got {self.max_tilt_deg}")
        check_lights(self.lights)


def capture_detector_samples(out_dir: Path, workcell: Workcell, cfg: DetectorCaptureConfig = DetectorCaptureConfig(),
                             say: Say = lambda _m: None, progress: Progress | None = None) -> Path:
    """Capture the HOG detector's training and test samples into ``out_dir``; returns it (resumable per scene).

    Layout: ``positives/sSSSSS_PP.png`` (``patch_px`` square patches of the parts at least
    ``positive_min_visible_fraction`` visible, cut from their truth boxes), ``negatives/SSSSSS.png``
    (the scene's view with every part taken out of the bin: a part-free image),
    ``scenes/SSSSSS.png`` (the frame) and ``scenes/SSSSSS.json`` (its truth boxes: parts at least
    ``truth_min_visible_fraction`` visible; written last, the resume marker), ``manifest.json``.
    Read them with :func:`load_detector_samples`.

    Raises:
        ConfigError: the workcell has no stager or labels, or lacks a light. DatasetError: ``out_dir``
        holds another configuration's captures.
    """
    stager = workcell.need_stager("capturing detector samples")
    workcell.need_labels("capturing detector samples")
    check_lights(cfg.lights, stager.light_presets)
    out = Path(out_dir)
    record = {"format": FORMAT_DETECTOR, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": cell_record(workcell), "camera": CAMERA}
    fp = fingerprint(record)
    claim_folder(out, fp, ("positives", "negatives", "scenes"))
    plan_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _HOG_STREAM]))
    counts = [int(plan_rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)) for _ in range(cfg.n_scenes)]
    for k in range(cfg.n_scenes):
        if not (out / "scenes" / f"{k:06d}.json").is_file():
            _capture_detector_scene(out, k, workcell, counts[k], cfg)
        if progress:
            progress(k + 1, cfg.n_scenes)
    scenes = [json.loads((out / "scenes" / f"{k:06d}.json").read_text()) for k in range(cfg.n_scenes)]
    n_pos = sum(len(s["positives"]) for s in scenes)
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fp, "complete": True, "kind": "hog-samples", "n_scenes": cfg.n_scenes,
        "n_positives": n_pos, "n_negatives": cfg.n_scenes})
    say(f"{n_pos} positive patches and {cfg.n_scenes} negative images in {out}")
    return out


def _capture_detector_scene(out: Path, k: int, workcell: Workcell, n_parts: int, cfg: DetectorCaptureConfig) -> None:
    stager = workcell.stager
    seed = scene_seed(cfg.seed, _HOG_STREAM, k)
    light = cfg.lights[k % len(cfg.lights)]
    shot = scan_scene(workcell, seed, n_parts, cfg.seed, _HOG_STREAM, k, light, cfg.camera_height_m,
                      cfg.max_tilt_deg, cfg.view_half_range_m)
    vis, ids, frame = shot.visibility, shot.instances, shot.frame
    truth = detected_boxes(ids, vis, cfg.truth_min_visible_fraction, cfg.edge_margin_px, cfg.box_scale)
    every = detected_boxes(ids, vis, 0.0, 0, 1.0)  # every visible part: not a place for negatives
    positives = []
    for pid, box in truth.items():
        if vis[pid].visible_fraction < cfg.positive_min_visible_fraction:
            continue
        patch, used = crop_box_patch(frame.rgb, box, cfg.patch_px)
        name = f"positives/s{k:06d}_{pid:02d}.png"
        write_png_atomic(out / name, patch)
        positives.append({"file": name, "part": pid, "box_px": rounded(used)})
    for pid in stager.part_ids():  # take every part out: the same view, part-free
        stager.remove_part(pid)
    stager.reseed_noise(seed + 1)
    write_png_atomic(out / "negatives" / f"{k:06d}.png", workcell.cell.capture(CAMERA).rgb)
    write_png_atomic(out / "scenes" / f"{k:06d}.png", frame.rgb)
    write_json_atomic(out / "scenes" / f"{k:06d}.json", {
        "scene": k, "seed": seed, "light": light, "n_parts": n_parts, "frame": f"scenes/{k:06d}.png",
        "negative": f"negatives/{k:06d}.png", "boxes_px": [rounded(b) for b in truth.values()],
        "parts": list(truth), "part_boxes_px": [rounded(b) for b in every.values()], "positives": positives,
        "T_base_camera": rounded(frame.T_base_camera)})


@dataclass(frozen=True, eq=False)
class DetectorSamples:
    """:func:`capture_detector_samples`' folder read back as RGB uint8 arrays.

    Attributes:
        positives: positive patches.
        negatives: negative (part-free) images.
        frames: the scene frames.
        boxes: per frame ``(M, 4)`` truth boxes, px (what a detector should find; for precision/recall).
        part_boxes: per frame ``(K, 4)`` boxes of every visible part, px (where no window is a negative).
    """

    positives: list[np.ndarray]
    negatives: list[np.ndarray]
    frames: list[np.ndarray]
    boxes: list[np.ndarray]
    part_boxes: list[np.ndarray]

    @property
    def scenes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(frame, part_boxes)`` pairs: :func:`~binpick.perception.hog_training.train_detector`'s ``scenes``."""
        return list(zip(self.frames, self.part_boxes))


def load_detector_samples(folder: Path, scenes: slice | None = None) -> DetectorSamples:
    """Read :func:`capture_detector_samples`' folder.

    Args:
        folder: the samples folder.
        scenes: which scenes (e.g. ``slice(0, 24)`` to train, ``slice(24, None)`` to test); None = all.

    Returns:
        The samples: the inputs of :func:`binpick.perception.hog_training.train_detector` and
        ``evaluate_detections``. Captures from before ``part_boxes_px`` was stored give the truth
        boxes as part boxes.
    """
    root = Path(folder)
    mpath = root / "manifest.json"
    if not mpath.is_file() or not json.loads(mpath.read_text()).get("complete"):
        raise DatasetError(f"{root} is not a finished detector-sample capture: rerun capture_detector_samples")
    manifest = json.loads(mpath.read_text())
    ks = list(range(int(manifest["n_scenes"])))[scenes or slice(None)]

    def rgb(path: Path) -> np.ndarray:
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise DatasetError(f"cannot read {path}: the capture is damaged, capture it again")
        return np.ascontiguousarray(img[..., ::-1])

    out = DetectorSamples([], [], [], [], [])
    for k in ks:
        s = json.loads((root / "scenes" / f"{k:06d}.json").read_text())
        out.positives.extend(rgb(root / p["file"]) for p in s["positives"])
        out.negatives.append(rgb(root / s["negative"]))
        out.frames.append(rgb(root / s["frame"]))
        out.boxes.append(np.asarray(s["boxes_px"], np.float64).reshape(-1, 4))
        out.part_boxes.append(np.asarray(s.get("part_boxes_px", s["boxes_px"]), np.float64).reshape(-1, 4))
    return out
