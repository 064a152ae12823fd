"""Captures from scan views over cluttered bins (seed 001 §4.1, §4.3): occlusion pairs and HOG detector samples.

The wrist_center camera is posed by IK (no simulated move) over a seeded cluttered bin; the true
instance masks give the detections. See :mod:`binpick.synth.pose_captures` for the pose samples
and the helpers both share.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.cell.sim.config import SimCellConfig
from binpick.errors import CellError, ConfigError, DatasetError
from binpick.geometry.transforms import (
    make_T,
)
from binpick.perception.occlusion_pairs import close_pairs, pair_patch
from binpick.perception.pose_estimate import crop_box_patch, square_box
from binpick.synth.pose_augment import OCCLUSION_LABELS
from binpick.synth.pose_captures import (
    CAMERA,
    DEFAULT_PART,
    Say,
    _apply_light,
    _check_lights,
    _check_range,
    _claim,
    _fingerprint,
    _r,
    _teleport_camera,
    mask_box,
    pose_cell_config,
    view_rotation,
)
from binpick.synth.writer import label_line

__all__ = ["DetectorCaptureConfig", "OcclusionCaptureConfig", "capture_detector_samples",
           "capture_occlusion_dataset", "DetectorSamples", "load_detector_samples", "occlusion_label",
           "scan_camera_pose"]

FORMAT_OCCLUSION = "binpick-occlusion-captures/1"
FORMAT_DETECTOR = "binpick-hog-samples/1"
_OCCL_STREAM = 0x6F63636C  # "occl"
_HOG_STREAM = 0x686F6773  # "hogs"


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
        lights: cycled over the scenes.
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
        _check_range("n_parts", self.n_parts, 2, 60)
        _check_range("camera_height_m", self.camera_height_m, 0.25, 1.2)
        if not 0.0 <= self.max_tilt_deg < 60.0 or not 0.0 < self.min_visible_fraction <= 1.0:
            raise ConfigError(f"max_tilt_deg must be in [0, 60) and min_visible_fraction in (0, 1], got "
                              f"{self.max_tilt_deg}, {self.min_visible_fraction}")
        if not self.close_factor > 0 or not self.box_scale > 0:
            raise ConfigError("close_factor and box_scale must be positive")
        _check_lights(self.lights)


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
        lights: cycled over the scenes.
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
        _check_range("n_parts", self.n_parts, 1, 60)
        _check_range("camera_height_m", self.camera_height_m, 0.25, 1.2)
        if not 0.0 <= self.max_tilt_deg < 60.0:
            raise ConfigError(f"max_tilt_deg must be in [0, 60), got {self.max_tilt_deg}")
        _check_lights(self.lights)




def scan_camera_pose(cell, rng: np.random.Generator, height_m: tuple[float, float], max_tilt_deg: float,
                     half_range_m: tuple[float, float]) -> np.ndarray:
    """A drawn scan view ``T_base_camera``: looking down (tilted up to ``max_tilt_deg``, any roll) at a point
    on the bin floor near its centre, from ``height_m`` above the floor."""
    b = cell.config.bin
    aim = np.array([b.center_xy_m[0] + rng.uniform(-half_range_m[0], half_range_m[0]),
                    b.center_xy_m[1] + rng.uniform(-half_range_m[1], half_range_m[1]), b.floor_thickness_m])
    tilt = np.arccos(rng.uniform(np.cos(np.radians(max_tilt_deg)), 1.0))
    R = view_rotation(np.array([0.0, 0.0, 1.0]), tilt, rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi))
    h = rng.uniform(*height_m)
    return make_T(R, aim - R[:, 2] * (h / max(-R[2, 2], 1e-6)))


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


# ----------------------------------------------------------------------------- folder bookkeeping




def _scan_scene(cell, seed: int, cfg_seed: int, stream: int, k: int, light: str, height: tuple[float, float],
                tilt_deg: float, half_range: tuple[float, float]):
    """Reset ``cell`` to bin ``seed``, set the light, put the camera at a drawn reachable scan view; returns the
    frame and the visibility of every part."""
    cell.reset(seed)
    _apply_light(cell, light, [cfg_seed, stream, k, 1])
    rng = np.random.default_rng(np.random.SeedSequence([cfg_seed, stream, k, 2]))
    T_tool_camera = cell.T_tool_camera(CAMERA)
    for _ in range(100):
        if _teleport_camera(cell, scan_camera_pose(cell, rng, height, tilt_deg, half_range), T_tool_camera):
            break
    else:
        raise CellError(f"no reachable scan view for scene {k}: lower camera_height_m or max_tilt_deg")
    from binpick.cell.sim.staging import reseed_sensor_noise

    reseed_sensor_noise(cell, seed)
    frame = cell.capture(CAMERA)
    vis, ids = cell.visibility(CAMERA)
    return frame, vis, ids


def _detected_boxes(ids: np.ndarray, vis: dict, min_fraction: float, margin: int,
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


def _scene_seed(cfg_seed: int, stream: int, k: int) -> int:
    # far from the episode seeds (0, 1, …) a run or a bench picks
    return 10_000_000 + int(np.random.SeedSequence([cfg_seed, stream, k]).generate_state(1)[0] % 1_000_000_000)


def capture_occlusion_dataset(out_dir: Path, cfg: OcclusionCaptureConfig = OcclusionCaptureConfig(),
                              cell_cfg: SimCellConfig | None = None, part: str = DEFAULT_PART,
                              say: Say = lambda _m: None,
                              progress: Callable[[int, int], None] | None = None) -> Path:
    """Capture the occlusion CNN's dataset into ``out_dir``; returns it (resumable per scene).

    Per scene: a cluttered bin, one scan view; the parts at least ``min_visible_fraction`` visible are
    the detections; every close pair (eq 4.21) in a seeded random order (A, B) gives
    ``images/sSSSSS_NN.png`` (A left) and a label line with ``occlusion`` (``left``/``right``/``same``,
    :func:`occlusion_label`) and ``class`` (its index in ``OCCLUSION_LABELS``).
    ``scenes/SSSSSS.json`` lists a scene's samples and is written last (resume marker).
    """
    from binpick.cell.sim.cell import SimCell

    out = Path(out_dir)
    base = pose_cell_config(cell_cfg, part, cfg.n_parts[0])
    record = {"format": FORMAT_OCCLUSION, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": base.to_dict(), "camera": CAMERA}
    fingerprint = _fingerprint(record)
    _claim(out, fingerprint, ("images", "scenes"))
    plan_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _OCCL_STREAM]))
    counts = [int(plan_rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)) for _ in range(cfg.n_scenes)]
    cells: dict[int, SimCell] = {}
    for k in range(cfg.n_scenes):
        if not (out / "scenes" / f"{k:06d}.json").is_file():
            n = counts[k]
            if n not in cells:
                cells[n] = SimCell(dataclasses.replace(base, n_parts=n))
            _capture_occlusion_scene(out, k, cells[n], cfg)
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
        **record, "fingerprint": fingerprint, "complete": True, "n_samples": len(labels), "kind": "occlusion",
        "classes": {str(i): c for i, c in enumerate(OCCLUSION_LABELS)}, "class_counts": counts_by,
        "interlocked_pairs_skipped": skipped})
    say(f"{len(labels)} occlusion pairs ({counts_by}) from {cfg.n_scenes} scenes in {out}")
    return out


def _capture_occlusion_scene(out: Path, k: int, cell, cfg: OcclusionCaptureConfig) -> None:
    seed = _scene_seed(cfg.seed, _OCCL_STREAM, k)
    light = cfg.lights[k % len(cfg.lights)]
    frame, vis, ids = _scan_scene(cell, seed, cfg.seed, _OCCL_STREAM, k, light, cfg.camera_height_m, cfg.max_tilt_deg,
                             cfg.view_half_range_m)
    boxes = _detected_boxes(ids, vis, cfg.min_visible_fraction, cfg.edge_margin_px, cfg.box_scale)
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
        patch = pair_patch(frame.rgb, boxes[a], boxes[b], size=cfg.patch_px)
        name = f"images/s{k:06d}_{n:02d}.png"
        write_png_atomic(out / name, patch)
        samples.append({"file": name, "occlusion": label, "class": OCCLUSION_LABELS.index(label),
                        "part_a": a, "part_b": b, "box_a_px": _r(boxes[a]), "box_b_px": _r(boxes[b]),
                        "scene": k, "scene_seed": seed, "light": light})
    write_json_atomic(out / "scenes" / f"{k:06d}.json", {
        "scene": k, "seed": seed, "light": light, "n_parts": cell.config.n_parts, "detections": len(pids),
        "T_base_camera": _r(frame.T_base_camera), "samples": samples, "interlocked_pairs": interlocked})


# ----------------------------------------------------------------------------- HOG detector samples


def capture_detector_samples(out_dir: Path, cfg: DetectorCaptureConfig = DetectorCaptureConfig(),
                             cell_cfg: SimCellConfig | None = None, part: str = DEFAULT_PART,
                             say: Say = lambda _m: None,
                             progress: Callable[[int, int], None] | None = None) -> Path:
    """Capture the HOG detector's training and test samples into ``out_dir``; returns it (resumable per scene).

    Layout: ``positives/sSSSSS_PP.png`` (``patch_px`` square patches of the parts at least
    ``positive_min_visible_fraction`` visible, cut from their truth boxes), ``negatives/SSSSSS.png``
    (the scene's view with every part taken out of the bin: a part-free image),
    ``scenes/SSSSSS.png`` (the frame) and ``scenes/SSSSSS.json`` (its truth boxes: parts at least
    ``truth_min_visible_fraction`` visible; written last, the resume marker), ``manifest.json``.
    Read them with :func:`load_detector_samples`.
    """
    from binpick.cell.sim.cell import SimCell

    out = Path(out_dir)
    base = pose_cell_config(cell_cfg, part, cfg.n_parts[0])
    record = {"format": FORMAT_DETECTOR, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": base.to_dict(), "camera": CAMERA}
    fingerprint = _fingerprint(record)
    _claim(out, fingerprint, ("positives", "negatives", "scenes"))
    plan_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _HOG_STREAM]))
    counts = [int(plan_rng.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)) for _ in range(cfg.n_scenes)]
    cells: dict[int, SimCell] = {}
    for k in range(cfg.n_scenes):
        if not (out / "scenes" / f"{k:06d}.json").is_file():
            n = counts[k]
            if n not in cells:
                cells[n] = SimCell(dataclasses.replace(base, n_parts=n))
            _capture_detector_scene(out, k, cells[n], cfg)
        if progress:
            progress(k + 1, cfg.n_scenes)
    scenes = [json.loads((out / "scenes" / f"{k:06d}.json").read_text()) for k in range(cfg.n_scenes)]
    n_pos = sum(len(s["positives"]) for s in scenes)
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fingerprint, "complete": True, "kind": "hog-samples", "n_scenes": cfg.n_scenes,
        "n_positives": n_pos, "n_negatives": cfg.n_scenes})
    say(f"{n_pos} positive patches and {cfg.n_scenes} negative images in {out}")
    return out


def _capture_detector_scene(out: Path, k: int, cell, cfg: DetectorCaptureConfig) -> None:
    from binpick.cell.sim.staging import reseed_sensor_noise

    seed = _scene_seed(cfg.seed, _HOG_STREAM, k)
    light = cfg.lights[k % len(cfg.lights)]
    frame, vis, ids = _scan_scene(cell, seed, cfg.seed, _HOG_STREAM, k, light, cfg.camera_height_m, cfg.max_tilt_deg,
                             cfg.view_half_range_m)
    truth = _detected_boxes(ids, vis, cfg.truth_min_visible_fraction, cfg.edge_margin_px, cfg.box_scale)
    every = _detected_boxes(ids, vis, 0.0, 0, 1.0)  # every visible part: not a place for negatives
    positives = []
    for pid, box in truth.items():
        if vis[pid].visible_fraction < cfg.positive_min_visible_fraction:
            continue
        patch, used = crop_box_patch(frame.rgb, box, cfg.patch_px)
        name = f"positives/s{k:06d}_{pid:02d}.png"
        write_png_atomic(out / name, patch)
        positives.append({"file": name, "part": pid, "box_px": _r(used)})
    for pid in cell.parts_in_bin():  # take every part out: the same view, part-free
        cell._park(pid, "pending")
    import mujoco

    mujoco.mj_forward(cell.model, cell.data)
    reseed_sensor_noise(cell, seed + 1)
    write_png_atomic(out / "negatives" / f"{k:06d}.png", cell.capture(CAMERA).rgb)
    write_png_atomic(out / "scenes" / f"{k:06d}.png", frame.rgb)
    write_json_atomic(out / "scenes" / f"{k:06d}.json", {
        "scene": k, "seed": seed, "light": light, "n_parts": cell.config.n_parts, "frame": f"scenes/{k:06d}.png",
        "negative": f"negatives/{k:06d}.png", "boxes_px": [_r(b) for b in truth.values()],
        "parts": list(truth), "part_boxes_px": [_r(b) for b in every.values()], "positives": positives,
        "T_base_camera": _r(frame.T_base_camera)})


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
