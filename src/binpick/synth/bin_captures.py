"""RGB-D captures of cluttered bins in the cell, labelled from its instance masks (seed 002 §3).

One capture per seeded bin: the overhead RGB and depth, cropped to the bin
(:mod:`binpick.synth.bin_roi`), with the 5-class surface/border mask of §3.2
and the instance ids. The folder is a ``binpick synth``-style dataset, so the
shared trainer reads it::

    images/NNNNNN.png     RGB crop
    masks/NNNNNN.png      uint8 classes: 0 background, k surface of class k, K + k its border
    instances/NNNNNN.png  uint16 part ids (0 = none)
    depth/NNNNNN.png      uint16 depth in 0.1 mm (0 = unknown)
    labels/NNNNNN.json    the sample's label line, written last (resume marker)
    labels.jsonl, manifest.json

The same seed gives the same captures; rerunning into the folder resumes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.errors import ConfigError, DatasetError
from binpick.synth.bin_roi import Roi, bin_roi_px, crop_padded
from binpick.synth.border_labels import class_names, surface_border_mask
from binpick.synth.writer import label_line

__all__ = ["BinCaptureConfig", "capture_bins", "DEPTH_UNIT_M", "capture_roi", "part_classes"]

DEPTH_UNIT_M = 1e-4  # depth PNGs store 0.1 mm steps (uint16 covers 6.5 m)
FORMAT = "binpick-bins/1"
Say = Callable[[str], None]


@dataclass(frozen=True)
class BinCaptureConfig:
    """What the captures show. The cell's part types (``SimCellConfig.parts``) are the object classes."""

    n_images: int = 74  # seed 002 §3.1
    n_parts: tuple[int, int] = (8, 24)  # parts per bin, drawn uniformly (inclusive)
    lights: tuple[str, ...] = ("strong", "mixed", "weak")  # cycled over the captures
    border_px: int = 8  # width of the border band, full-resolution pixels (§3.2; ≈ 8 mm in the cell)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_images < 1:
            raise ConfigError(f"n_images must be >= 1, got {self.n_images}")
        lo, hi = self.n_parts
        if not 1 <= lo <= hi <= 60:
            raise ConfigError(f"n_parts must be (low, high) with 1 <= low <= high <= 60, got {self.n_parts}")
        if self.border_px < 0:
            raise ConfigError(f"border_px must be >= 0, got {self.border_px}")


def part_classes(cell) -> dict[str, int]:
    """Object class of each of the cell's part types (``PartState.name``): 1, 2, … in the configured order."""
    return {name: k + 1 for k, name in enumerate(cell.part_types)}


def capture_roi(cell, frame) -> Roi:
    """The bin's ROI in ``frame`` (an overhead capture of ``cell``), from the cell's bin geometry."""
    b = cell.config.bin
    return bin_roi_px(frame.intrinsics, frame.T_base_camera, b.center_xy_m, b.inner_size_m,
                      b.floor_thickness_m, b.wall_height_m)


def capture_bins(out_dir: Path, cell_cfg, cfg: BinCaptureConfig, say: Say = lambda _m: None,
                 progress: Callable[[int, int], None] | None = None) -> Path:
    """Capture ``cfg.n_images`` labelled bins into ``out_dir``; returns it. Resumes a partial run.

    Raises:
        DatasetError: ``out_dir`` holds captures of another configuration.
    """
    from binpick.cell.sim.cell import SimCell

    out = Path(out_dir)
    probe = SimCell(cell_cfg)
    classes = part_classes(probe)
    record = {"format": FORMAT, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": cell_cfg.to_dict(), "classes_by_part": classes}
    fingerprint = hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]
    _check_same_run(out, fingerprint)
    for sub in ("images", "masks", "instances", "depth", "labels"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "fingerprint.json", {"fingerprint": fingerprint})
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 2]))
    plan = [(int(rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)), cfg.lights[i % len(cfg.lights)])
            for i in range(cfg.n_images)]
    cells: dict[tuple[int, str], SimCell] = {(cell_cfg.n_parts, cell_cfg.light): probe}
    for i, (n_parts, light) in enumerate(plan):
        if not (out / "labels" / f"{i:06d}.json").is_file():
            key = (n_parts, light)
            if key not in cells:
                cells[key] = SimCell(dataclasses.replace(cell_cfg, n_parts=n_parts, light=light))
            # seeds far from the episode seeds (0, 1, …) a run or a bench picks in
            _capture_one(out, i, cells[key], cfg, classes, seed=1_000_000 * (cfg.seed + 1) + i)
        if progress:
            progress(i + 1, cfg.n_images)
    labels = [json.loads((out / "labels" / f"{i:06d}.json").read_text()) for i in range(cfg.n_images)]
    write_bytes_atomic(out / "labels.jsonl", b"".join(label_line(lb) for lb in labels))
    n = len(classes)
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fingerprint, "complete": True, "n_samples": cfg.n_images,
        "classes": {str(k): v for k, v in class_names(list(classes)).items()}, "n_object_classes": n,
        "surface_classes": list(range(1, n + 1)), "border_classes": list(range(n + 1, 2 * n + 1)),
        "depth_unit_m": DEPTH_UNIT_M})
    say(f"{cfg.n_images} labelled bin captures in {out}")
    return out


def _check_same_run(out: Path, fingerprint: str) -> None:
    f = out / "fingerprint.json"
    if f.is_file() and json.loads(f.read_text()).get("fingerprint") != fingerprint:
        raise DatasetError(f"{out} holds captures of another configuration: use a new folder or delete it")


def _capture_one(out: Path, i: int, cell, cfg: BinCaptureConfig, classes: dict[str, int], seed: int) -> None:
    cell.reset(seed)
    frame = cell.capture("overhead")
    if frame.depth_m is None:
        raise ConfigError("the overhead camera has no depth: set has_depth for it in the cell's cameras")
    roi = capture_roi(cell, frame)
    ids = crop_padded(cell.render_truth("overhead")["instances"], roi)
    seen = set(np.unique(ids).tolist())
    instance_class = {p.id: classes[p.name] for p in cell.part_states() if p.id in seen}
    mask = surface_border_mask(ids.astype(np.int32), instance_class, len(classes), cfg.border_px)
    depth = np.round(crop_padded(frame.depth_m, roi) / DEPTH_UNIT_M)
    stem = f"{i:06d}"
    write_png_atomic(out / "images" / f"{stem}.png", crop_padded(frame.rgb, roi))
    write_png_atomic(out / "masks" / f"{stem}.png", mask)
    write_png_atomic(out / "instances" / f"{stem}.png", ids.astype(np.uint16))
    write_png_atomic(out / "depth" / f"{stem}.png", np.clip(depth, 0, 65535).astype(np.uint16))
    intr = frame.intrinsics
    label = {"file": f"images/{stem}.png", "mask": f"masks/{stem}.png", "instances": f"instances/{stem}.png",
             "depth": f"depth/{stem}.png", "seed": seed, "light": cell.config.light,
             "n_parts": cell.config.n_parts, "roi_xywh": [roi.x, roi.y, roi.w, roi.h],
             "instance_class": {str(k): v for k, v in instance_class.items()},
             "intrinsics": {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy,
                            "cx": intr.cx, "cy": intr.cy, "dist": list(intr.dist)},
             "T_base_camera": np.asarray(frame.T_base_camera).round(9).tolist()}
    write_bytes_atomic(out / "labels" / f"{stem}.json", label_line(label))
