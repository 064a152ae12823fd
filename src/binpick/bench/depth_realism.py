"""``binpick bench depth``: the cell's simulated depth against real RGB-D frames of bins.

The measures (:mod:`binpick.bench.depth_measures`) of each real frame where the shared data is
there (skipped otherwise), and of ``cell_frames`` overhead frames of the cell (a bin of parts after
``home()``); then, per measure, the range over the real bin frames and whether every cell frame
lies in it.

Real frames (16-bit depth PNGs, 0 = missing):

* ``arc-bins/``: a bin seen by two cameras and a tote by a third (``bin-cam0``, ``bin-cam1``,
  ``tote-cam2``, 0.1 mm units), each with an empty-bin frame of the same camera (``empty-camN``),
  whose floor (:func:`~binpick.bench.depth_measures.floor_region`) is the bin region. These are
  the **reference**: bin scenes, like the cell's.
* ``uois-tabletop/``: nine tabletop frames (mm units), their region the table's own plane; reported
  beside, not part of the reference range (no bin).

Like is compared with like: the cell's region is the floor of its empty bin (the same cell with no
parts, through the same depth sensor model), not the table around the bin that its overhead camera
also sees. The whole-image hole fractions are reported too, but the real frames' are mostly the
background beyond the bins (out of range, off the sensor), which the cell has none of.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from binpick.bench.depth_measures import EdgeParams, depth_measures, floor_region
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.config_override import apply_overrides

__all__ = [
    "REAL_ARC",
    "DepthRealismConfig",
    "cell_frames",
    "read_depth_png",
    "read_intrinsics_yaml",
    "real_frames",
    "reference_ranges",
    "run_depth_realism",
]

#: ``(object frame, empty frame, intrinsics file)`` of the arc-bins frames.
REAL_ARC: tuple[tuple[str, str, str], ...] = (
    ("bin-cam0", "empty-cam0", "cam0"), ("bin-cam1", "empty-cam1", "cam1"), ("tote-cam2", "empty-cam2", "cam2"))
#: The measures whose real range the cell is held to (inside the bin: the whole image is not like with like).
COMPARED: tuple[str, ...] = ("hole_fraction_region", "hole_fraction_near_edges", "hole_fraction_flat",
                             "flying_pixel_share")

Pinhole = tuple[float, float, float, float]  # fx, fy, cx, cy (pixels)


@dataclass(frozen=True)
class DepthRealismConfig:
    """What ``bench depth`` measures."""

    real_dir: Path = Path("../shared/data")  # holds arc-bins/ and uois-tabletop/; missing: skipped
    cell_frames: int = 4
    first_seed: int = 0
    parts: tuple[str, ...] = ("cuboid", "octagonal_prism")
    n_parts: int = 12
    cell_overrides: tuple[str, ...] = ()  # ``key=value`` cell settings, e.g. a depth sensor model's fields
    edge: EdgeParams = field(default_factory=EdgeParams)


def read_depth_png(path: Path, unit_m: float) -> np.ndarray:
    """``(H, W)`` float32 metres from a 16-bit depth PNG in units of ``unit_m`` (0 stays 0)."""
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.ndim != 2:
        raise ValueError(f"{path} is not a single-channel depth image")
    return raw.astype(np.float32) * np.float32(unit_m)


def read_intrinsics_yaml(path: Path) -> Pinhole:
    """``(fx, fy, cx, cy)`` pixels from an OpenCV FileStorage file's ``camera_matrix``."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        K = fs.getNode("camera_matrix").mat()
    finally:
        fs.release()
    if K is None or K.shape != (3, 3):
        raise ValueError(f"{path} has no 3x3 camera_matrix")
    return float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])


def _rounded(m: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if math.isnan(v) else round(v, 4)) for k, v in m.items()}


def real_frames(real_dir: Path, edge: EdgeParams) -> dict[str, dict]:
    """The measures of every real frame found under ``real_dir`` (``{}`` where none is there)."""
    out: dict[str, dict] = {}
    arc = real_dir / "arc-bins"
    for obj, empty, cam in REAL_ARC:
        files = [arc / f"{obj}.depth.png", arc / f"{empty}.depth.png", arc / f"{cam}.yaml"]
        if not all(f.is_file() for f in files):
            continue
        K = read_intrinsics_yaml(files[2])
        region = floor_region(read_depth_png(files[1], 1e-4), *K)
        for name, f in ((obj, files[0]), (empty, files[1])):
            out[f"arc-bins/{name}"] = {"set": "arc-bins", "kind": "empty" if name == empty else "objects",
                                       "region_share": round(float(region.mean()), 4),
                                       **_rounded(depth_measures(read_depth_png(f, 1e-4), region, edge))}
    uois = real_dir / "uois-tabletop"
    if (uois / "camera.yaml").is_file():
        K = read_intrinsics_yaml(uois / "camera.yaml")
        for f in sorted(uois.glob("image_*_depth.png")):
            d = read_depth_png(f, 1e-3)
            region = floor_region(d, *K)
            out[f"uois-tabletop/{f.stem}"] = {"set": "uois-tabletop", "kind": "objects",
                                              "region_share": round(float(region.mean()), 4),
                                              **_rounded(depth_measures(d, region, edge))}
    return out


def _cell_config(cfg: DepthRealismConfig, n_parts: int, seed: int) -> SimCellConfig:
    base = SimCellConfig(parts=cfg.parts, n_parts=n_parts, seed=seed)
    return apply_overrides(base, list(cfg.cell_overrides))


def _overhead_depth(cell_cfg: SimCellConfig) -> tuple[np.ndarray, Pinhole]:
    cell = SimCell(cell_cfg)
    try:
        cell.home()
        f = cell.capture("overhead")
    finally:
        cell.rig.close()
    intr = f.meta.get("depth_intrinsics", f.intrinsics)
    return f.depth_m, (intr.fx, intr.fy, intr.cx, intr.cy)


def cell_frames(cfg: DepthRealismConfig, say: Callable[[str], None] = lambda _m: None) -> dict[str, dict]:
    """The measures of ``cfg.cell_frames`` overhead frames (seeds from ``first_seed``) and of the empty
    bin whose floor is their region."""
    empty, K = _overhead_depth(_cell_config(cfg, 0, cfg.first_seed))
    region = floor_region(empty, *K)
    out = {"cell/empty": {"set": "cell", "kind": "empty", "region_share": round(float(region.mean()), 4),
                          **_rounded(depth_measures(empty, region, cfg.edge))}}
    for seed in range(cfg.first_seed, cfg.first_seed + cfg.cell_frames):
        say(f"cell frame, seed {seed}")
        depth, _ = _overhead_depth(_cell_config(cfg, cfg.n_parts, seed))
        out[f"cell/seed{seed}"] = {"set": "cell", "kind": "objects", "seed": seed,
                                   "region_share": round(float(region.mean()), 4),
                                   **_rounded(depth_measures(depth, region, cfg.edge))}
    return out


def reference_ranges(frames: dict[str, dict], kind: str = "objects", ref_set: str = "arc-bins"
                     ) -> dict[str, list[float] | None]:
    """``[min, max]`` of each measure over the ``ref_set`` frames of ``kind`` (None: no such frame)."""
    ref = [m for m in frames.values() if m["set"] == ref_set and m["kind"] == kind]
    keys = ("hole_fraction",) + COMPARED
    return {k: ([min(v), max(v)] if (v := [m[k] for m in ref if m.get(k) is not None]) else None) for k in keys}


def _within(frames: dict[str, dict], ranges: dict[str, list[float] | None], kind: str) -> dict[str, bool | None]:
    cell = [m for m in frames.values() if m["set"] == "cell" and m["kind"] == kind]
    out: dict[str, bool | None] = {}
    for k, r in ranges.items():
        vals = [m[k] for m in cell if m.get(k) is not None]
        out[k] = None if r is None or not vals else all(r[0] <= v <= r[1] for v in vals)
    return out


def run_depth_realism(cfg: DepthRealismConfig, say: Callable[[str], None] = lambda _m: None) -> dict:
    """Every measure of the module docstring, as plain data for JSON."""
    t0 = time.perf_counter()
    frames = real_frames(Path(cfg.real_dir), cfg.edge)
    say(f"{len(frames)} real frames measured" if frames else f"no real frames under {cfg.real_dir}: skipped")
    frames.update(cell_frames(cfg, say))
    ranges = reference_ranges(frames)
    empty_ranges = reference_ranges(frames, "empty")
    cell_objects = [m for m in frames.values() if m["set"] == "cell" and m["kind"] == "objects"]
    return {
        "config": {**dataclasses.asdict(cfg), "real_dir": str(cfg.real_dir)},
        "frames": frames,
        "real_range": ranges,  # arc-bins bin/tote frames with objects
        "real_range_empty": empty_ranges,
        "cell_mean": {k: (round(float(np.mean(v)), 4) if (v := [m[k] for m in cell_objects
                                                                 if m.get(k) is not None]) else None)
                      for k in ranges},
        "cell_within_real_range": _within(frames, ranges, "objects"),
        "cell_empty_within_real_range": _within(frames, empty_ranges, "empty"),
        "compared": list(COMPARED),
        "seconds": round(time.perf_counter() - t0, 1),
    }
