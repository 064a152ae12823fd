"""Seed 001's occlusion dataset gathered in the cell (§4.3): pairs of close detections, labelled by the scene.

Cluttered bins seen from scan views (:mod:`binpick.collect.scan_views`); every
pair of close detections (eq 4.21) gives a 32×32 patch
(:func:`binpick.perception.occlusion_pairs.pair_patch`, A on the left) labelled
``left`` / ``right`` / ``same`` from the label source's occlusion relations
(``visibility(...).occluded_by``) instead of by hand.

Layout::

    images/sSSSSS_NN.png   pair patch (A left)
    scenes/SSSSSS.json     a scene's samples; written last (resume marker)
    labels.jsonl, manifest.json, fingerprint.json
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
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
from binpick.perception.occlusion_pairs import OCCLUSION_LABELS, close_pairs, pair_patch
from binpick.synth.writer import label_line

__all__ = ["FORMAT_OCCLUSION", "OcclusionCaptureConfig", "capture_occlusion_dataset", "occlusion_label"]

FORMAT_OCCLUSION = "binpick-occlusion-captures/1"
_OCCL_STREAM = 0x6F63636C  # "occl"


@dataclass(frozen=True)
class OcclusionCaptureConfig:
    """How the occlusion dataset is gathered (thesis §4.3; labels from the cell, not by hand).

    Attributes:
        n_scenes: cluttered bins, one scan view each.
        n_parts: parts per bin, drawn uniformly (inclusive); the bin's first layer holds 12 octagonal
            prisms side by side, so parts lie on others only beyond that.
        camera_height_m: camera height above the bin floor at the scan view (thesis: 0.6 m above the part).
        max_tilt_deg: tilt of the scan view from straight down.
        view_half_range_m: the camera looks at a point within ± this of the bin centre (x, y).
        min_visible_fraction: a part counts as detected when at least this share of it is visible
            (heavily covered parts are neither found by a detector nor paired).
        edge_margin_px: detected parts' boxes must lie this far inside the image.
        close_factor: eq 4.21's 1.4.
        box_scale: square box side over the larger side of the visible mask's bounding box.
        patch_px: side of the stored patch (32).
        lights: cycled over the scenes (the stager's light presets, checked when capturing).
        seed: every draw derives from it.
    """

    n_scenes: int = 100
    n_parts: tuple[int, int] = (14, 30)
    camera_height_m: tuple[float, float] = (0.45, 0.65)
    max_tilt_deg: float = 15.0
    view_half_range_m: tuple[float, float] = (0.1, 0.07)
    min_visible_fraction: float = 0.4
    edge_margin_px: int = 2
    close_factor: float = 1.4
    box_scale: float = 1.1
    patch_px: int = 32
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_scenes < 1 or self.patch_px < 4:
            raise ConfigError(f"n_scenes must be >= 1 and patch_px >= 4, got {self.n_scenes}, {self.patch_px}")
        check_range("n_parts", self.n_parts, 2, 60)
        check_range("camera_height_m", self.camera_height_m, 0.25, 1.2)
        if not 0.0 <= self.max_tilt_deg < 60.0 or not 0.0 < self.min_visible_fraction <= 1.0:
            raise ConfigError(f"max_tilt_deg must be in [0, 60) and min_visible_fraction in (0, 1], got "
                              f"{self.max_tilt_deg}, {self.min_visible_fraction}")
        if not self.close_factor > 0 or not self.box_scale > 0:
            raise ConfigError("close_factor and box_scale must be positive")
        check_lights(self.lights)


def occlusion_label(a: int, b: int, occluded_by: dict[int, tuple[int, ...]]) -> str | None:
    """Label of the pair patch with part ``a`` on the left and ``b`` on the right (eq 4.22).

    ``"right"`` when ``b`` is seen in front of ``a`` (lies on top of it), ``"left"`` when ``a`` is in
    front of ``b``, ``"same"`` when neither; None when each hides the other (interlocked: no
    single answer, the pair is left out).
    """
    b_on_a = b in occluded_by.get(a, ())
    a_on_b = a in occluded_by.get(b, ())
    if b_on_a and a_on_b:
        return None
    return "right" if b_on_a else "left" if a_on_b else "same"


def capture_occlusion_dataset(out_dir: Path, workcell: Workcell,
                              cfg: OcclusionCaptureConfig = OcclusionCaptureConfig(), say: Say = lambda _m: None,
                              progress: Progress | None = None) -> Path:
    """Capture the occlusion CNN's dataset into ``out_dir``; returns it (resumable per scene).

    Per scene: a cluttered bin of the workcell's parts, one scan view; the parts at least
    ``min_visible_fraction`` visible are the detections; every close pair (eq 4.21) in a seeded random
    order (A, B) gives ``images/sSSSSS_NN.png`` (A left) and a label line with ``occlusion``
    (``left``/``right``/``same``, :func:`occlusion_label`) and ``class`` (its index in ``OCCLUSION_LABELS``).
    ``scenes/SSSSSS.json`` lists a scene's samples and is written last (resume marker).

    Raises:
        ConfigError: the workcell has no stager or labels, or lacks a light. DatasetError: ``out_dir``
        holds another configuration's captures, or too few pairs were found.
    """
    stager = workcell.need_stager("capturing occlusion pairs")
    workcell.need_labels("capturing occlusion pairs")
    check_lights(cfg.lights, stager.light_presets)
    out = Path(out_dir)
    record = {"format": FORMAT_OCCLUSION, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": cell_record(workcell), "camera": CAMERA}
    fp = fingerprint(record)
    claim_folder(out, fp, ("images", "scenes"))
    plan_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _OCCL_STREAM]))
    counts = [int(plan_rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)) for _ in range(cfg.n_scenes)]
    for k in range(cfg.n_scenes):
        if not (out / "scenes" / f"{k:06d}.json").is_file():
            _capture_occlusion_scene(out, k, workcell, counts[k], cfg)
        if progress:
            progress(k + 1, cfg.n_scenes)
    labels, skipped = [], 0
    for k in range(cfg.n_scenes):
        scene = json.loads((out / "scenes" / f"{k:06d}.json").read_text())
        labels += scene["samples"]
        skipped += scene["interlocked_pairs"]
    if len(labels) < 2:
        raise DatasetError(f"only {len(labels)} close pairs in {cfg.n_scenes} scenes: capture more scenes "
                           "or more parts per bin")
    write_bytes_atomic(out / "labels.jsonl", b"".join(label_line(lb) for lb in labels))
    counts_by = {c: sum(lb["occlusion"] == c for lb in labels) for c in OCCLUSION_LABELS}
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fp, "complete": True, "n_samples": len(labels), "kind": "occlusion",
        "classes": {str(i): c for i, c in enumerate(OCCLUSION_LABELS)}, "class_counts": counts_by,
        "interlocked_pairs_skipped": skipped})
    say(f"{len(labels)} occlusion pairs ({counts_by}) from {cfg.n_scenes} scenes in {out}")
    return out


def _capture_occlusion_scene(out: Path, k: int, workcell: Workcell, n_parts: int,
                             cfg: OcclusionCaptureConfig) -> None:
    seed = scene_seed(cfg.seed, _OCCL_STREAM, k)
    light = cfg.lights[k % len(cfg.lights)]
    shot = scan_scene(workcell, seed, n_parts, cfg.seed, _OCCL_STREAM, k, light, cfg.camera_height_m,
                      cfg.max_tilt_deg, cfg.view_half_range_m)
    vis = shot.visibility
    boxes = detected_boxes(shot.instances, vis, cfg.min_visible_fraction, cfg.edge_margin_px, cfg.box_scale)
    pids = sorted(boxes)
    occluded_by = {pid: v.occluded_by for pid, v in vis.items()}
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _OCCL_STREAM, k, 3]))
    samples, interlocked = [], 0
    pairs = close_pairs(np.array([boxes[p] for p in pids]).reshape(-1, 4), cfg.close_factor)
    swaps = rng.random(len(pairs)) < 0.5
    for n, ((i, j), swap) in enumerate(zip(pairs, swaps)):
        a, b = (pids[j], pids[i]) if swap else (pids[i], pids[j])
        label = occlusion_label(a, b, occluded_by)
        if label is None:
            interlocked += 1
            continue
        patch = pair_patch(shot.frame.rgb, boxes[a], boxes[b], size=cfg.patch_px)
        name = f"images/s{k:06d}_{n:02d}.png"
        write_png_atomic(out / name, patch)
        samples.append({"file": name, "occlusion": label, "class": OCCLUSION_LABELS.index(label),
                        "part_a": a, "part_b": b, "box_a_px": rounded(boxes[a]), "box_b_px": rounded(boxes[b]),
                        "scene": k, "scene_seed": seed, "light": light})
    write_json_atomic(out / "scenes" / f"{k:06d}.json", {
        "scene": k, "seed": seed, "light": light, "n_parts": n_parts, "detections": len(pids),
        "T_base_camera": rounded(shot.frame.T_base_camera), "samples": samples, "interlocked_pairs": interlocked})
