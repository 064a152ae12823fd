"""Overhead RGB-D captures of cluttered bins (seed 002 §3): labelled by the label source, or to annotate.

One capture per bin: the overhead RGB and depth, cropped to the bin
(:mod:`binpick.perception.bin_roi`). With a stager each capture is a freshly
seeded bin; with labels it also gets the 5-class surface/border mask of §3.2
and the instance ids, and the folder is a dataset the shared trainer reads::

    images/NNNNNN.png     RGB crop
    masks/NNNNNN.png      uint8 classes: 0 background, k surface of class k, K + k its border
    instances/NNNNNN.png  uint16 part ids (0 = none)
    depth/NNNNNN.png      uint16 depth in 0.1 mm (0 = unknown)
    labels/NNNNNN.json    the sample's label line, written last (resume marker)
    labels.jsonl, manifest.json, fingerprint.json

Without labels (a real cell) the crops are written unlabelled, for a person to
annotate (``binpick bins import`` reads COCO or LabelMe polygons of
``images/``)::

    images/NNNNNN.png, depth/NNNNNN.png
    captures/NNNNNN.json  what was shot (crop, camera); written last (resume marker)
    manifest.json         ``"labelled": false`` and ``"needs_annotations"``: what to do next

The same seed gives the same captures; rerunning into the folder resumes.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame
from binpick.collect.labels import LabelSource
from binpick.collect.records import (
    Progress,
    Say,
    cell_record,
    check_lights,
    claim_folder,
    fingerprint,
    intrinsics_dict,
)
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError
from binpick.perception.bin_roi import Roi, bin_roi_px, crop_padded
from binpick.synth.border_labels import class_names, surface_border_mask
from binpick.synth.writer import label_line

__all__ = ["BinCaptureConfig", "CAMERA", "DEPTH_UNIT_M", "FORMAT", "FORMAT_UNLABELLED", "capture_bins", "capture_roi",
           "part_classes"]

DEPTH_UNIT_M = 1e-4  # depth PNGs store 0.1 mm steps (uint16 covers 6.5 m)
FORMAT = "binpick-bins/1"
FORMAT_UNLABELLED = "binpick-bins-unlabelled/1"
CAMERA = "overhead"
NextBin = Callable[[int], None]
"""``next_bin(i)``: change the bin before capture ``i`` on a cell without a stager (stir it, or ask someone to)."""


@dataclass(frozen=True)
class BinCaptureConfig:
    """What the captures show. The label source's part types are the object classes.

    Attributes:
        n_images: captures (seed 002 §3.1: 74).
        n_parts: parts per bin, drawn uniformly (inclusive); with a stager only.
        lights: cycled over the captures; with a stager only (its light presets).
        border_px: width of the border band, full-resolution pixels (§3.2; ≈ 8 mm in the cell).
        seed: every draw derives from it.
    """

    n_images: int = 74
    n_parts: tuple[int, int] = (8, 24)
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    border_px: int = 8
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_images < 1:
            raise ConfigError(f"n_images must be >= 1, got {self.n_images}")
        lo, hi = self.n_parts
        if not 1 <= lo <= hi <= 60:
            raise ConfigError(f"n_parts must be (low, high) with 1 <= low <= high <= 60, got {self.n_parts}")
        if self.border_px < 0:
            raise ConfigError(f"border_px must be >= 0, got {self.border_px}")


def part_classes(labels: LabelSource) -> dict[str, int]:
    """Object class of each part type (``PartState.name``): 1, 2, … in the label source's order."""
    return {name: k + 1 for k, name in enumerate(labels.part_types())}


def capture_roi(bin_region: BinRegion, frame: Frame) -> Roi:
    """The bin's ROI in ``frame`` (an overhead capture), from the bin's inside."""
    b = bin_region
    return bin_roi_px(frame.intrinsics, frame.T_base_camera, b.center_xy_m, b.inner_size_m, b.floor_z_m, b.rim_z_m)


@dataclass(frozen=True)
class _Shot:
    """One capture's plan: the bin seed, part count and light (None each on a cell without a stager)."""

    seed: int | None
    n_parts: int | None
    light: str | None


def capture_bins(out_dir: Path, workcell: Workcell, cfg: BinCaptureConfig, say: Say = lambda _m: None,
                 progress: Progress | None = None, next_bin: NextBin | None = None) -> Path:
    """Capture ``cfg.n_images`` bins into ``out_dir``; returns it. Resumes a partial run.

    With a stager, capture ``i`` is a fresh bin (seed, ``n_parts`` and light drawn from ``cfg.seed``);
    without one, the bin in the cell as it is, after ``next_bin(i)`` (when given) and with the arm home.
    With labels, each capture is labelled; without, the folder is to be annotated (its manifest says so).

    Raises:
        ConfigError: the overhead camera has no depth; a light the stager lacks.
        DatasetError: ``out_dir`` holds captures of another configuration.
    """
    out = Path(out_dir)
    labels, stager = workcell.labels, workcell.stager
    if stager is not None:
        check_lights(cfg.lights, stager.light_presets)
    classes = part_classes(labels) if labels is not None else None
    record = {"format": FORMAT if labels is not None else FORMAT_UNLABELLED, "version": __version__,
              "capture": dataclasses.asdict(cfg), "cell": cell_record(workcell),
              **({"classes_by_part": classes} if classes is not None else {})}
    fp = fingerprint(record)
    marker = "labels" if labels is not None else "captures"
    subdirs = ("images", "masks", "instances", "depth", "labels") if labels is not None else ("images", "depth", marker)
    claim_folder(out, fp, subdirs)
    for i, shot in enumerate(_plan(cfg, stager is not None)):
        if not (out / marker / f"{i:06d}.json").is_file():
            frame = _shoot(workcell, i, shot, next_bin)
            _write_capture(out, i, workcell, frame, shot, classes, cfg.border_px)
        if progress:
            progress(i + 1, cfg.n_images)
    if classes is None:
        return _finish_unlabelled(out, cfg, record, fp, say)
    lines = [json.loads((out / "labels" / f"{i:06d}.json").read_text()) for i in range(cfg.n_images)]
    write_bytes_atomic(out / "labels.jsonl", b"".join(label_line(lb) for lb in lines))
    n = len(classes)
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fp, "complete": True, "n_samples": cfg.n_images,
        "classes": {str(k): v for k, v in class_names(list(classes)).items()}, "n_object_classes": n,
        "surface_classes": list(range(1, n + 1)), "border_classes": list(range(n + 1, 2 * n + 1)),
        "depth_unit_m": DEPTH_UNIT_M})
    say(f"{cfg.n_images} labelled bin captures in {out}")
    return out


def _plan(cfg: BinCaptureConfig, staged: bool) -> list[_Shot]:
    """Each capture's bin: seeds far from the episode seeds (0, 1, …) a run or a bench picks in."""
    if not staged:
        return [_Shot(None, None, None)] * cfg.n_images
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 2]))
    return [_Shot(1_000_000 * (cfg.seed + 1) + i, int(rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)),
                  cfg.lights[i % len(cfg.lights)]) for i in range(cfg.n_images)]


def _shoot(workcell: Workcell, i: int, shot: _Shot, next_bin: NextBin | None) -> Frame:
    """Stage capture ``i``'s bin (or let ``next_bin`` change the real one, the arm home) and shoot it."""
    if workcell.stager is not None:
        workcell.stager.new_bin(shot.seed, shot.n_parts, shot.light)
    else:
        if next_bin is not None:
            next_bin(i)
        workcell.cell.home()
    frame = workcell.cell.capture(CAMERA)
    if frame.depth_m is None:
        raise ConfigError(f"the {CAMERA} camera has no depth: set has_depth for it in the cell's cameras")
    return frame


def _write_capture(out: Path, i: int, workcell: Workcell, frame: Frame, shot: _Shot, classes: dict[str, int] | None,
                   border_px: int) -> None:
    """The crops (and, with ``classes``, the masks and instances), then the sample's record (resume marker)."""
    roi = capture_roi(workcell.cell.describe().bin, frame)
    depth = np.round(crop_padded(frame.depth_m, roi) / DEPTH_UNIT_M)
    stem = f"{i:06d}"
    write_png_atomic(out / "images" / f"{stem}.png", crop_padded(frame.rgb, roi))
    if classes is not None:
        ids = crop_padded(workcell.labels.render_truth(CAMERA)["instances"], roi)
        seen = set(np.unique(ids).tolist())
        instance_class = {p.id: classes[p.name] for p in workcell.labels.part_states() if p.id in seen}
        mask = surface_border_mask(ids.astype(np.int32), instance_class, len(classes), border_px)
        write_png_atomic(out / "masks" / f"{stem}.png", mask)
        write_png_atomic(out / "instances" / f"{stem}.png", ids.astype(np.uint16))
    write_png_atomic(out / "depth" / f"{stem}.png", np.clip(depth, 0, 65535).astype(np.uint16))
    record = {"file": f"images/{stem}.png"}
    if classes is not None:
        record |= {"mask": f"masks/{stem}.png", "instances": f"instances/{stem}.png"}
    record |= {"depth": f"depth/{stem}.png", "seed": shot.seed, "light": shot.light, "n_parts": shot.n_parts,
               "roi_xywh": [roi.x, roi.y, roi.w, roi.h]}
    if classes is not None:
        record["instance_class"] = {str(k): v for k, v in instance_class.items()}
    record |= {"intrinsics": intrinsics_dict(frame.intrinsics),
               "T_base_camera": np.asarray(frame.T_base_camera).round(9).tolist()}
    write_bytes_atomic(out / ("labels" if classes is not None else "captures") / f"{stem}.json", label_line(record))


def _finish_unlabelled(out: Path, cfg: BinCaptureConfig, record: dict, fp: str, say: Say) -> Path:
    """``captures.jsonl`` and the manifest of an unlabelled folder: the crops await annotations."""
    lines = [json.loads((out / "captures" / f"{i:06d}.json").read_text()) for i in range(cfg.n_images)]
    write_bytes_atomic(out / "captures.jsonl", b"".join(label_line(lb) for lb in lines))
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fp, "complete": True, "labelled": False, "n_samples": cfg.n_images,
        "depth_unit_m": DEPTH_UNIT_M,
        "needs_annotations": "draw each part's outline on images/ (COCO or LabelMe polygons, class = part name), "
                             "then import them as a training set with `binpick bins import`"})
    say(f"{cfg.n_images} unlabelled bin captures in {out}: annotate images/ and import them with binpick bins import")
    return out
