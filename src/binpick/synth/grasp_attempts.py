"""Seed 003 §III-B's self-supervised grasp data: the cell's own grasp attempts, labelled by its grip sensor.

For every attempt the cell, with the parallel-jaw tool, shows a cluttered bin
to the overhead RGB-D camera; a grasp point is drawn inside one visible part's
instance contour (sampling method 3, the paper's) with a random angle; the
point's 3-D position comes from the depth image (:func:`~binpick.perception.grasp_pose.surface_point`);
the arm descends, closes, lifts and the grip check (the paper's pressure
sensor) labels the attempt. The patch centred on the grasp point and the tried
angle bin are stored with the label; no human labels anywhere.

Unlike a robot, the simulator puts the world back: every attempt of a scene
starts from the same settled bin (:func:`~binpick.cell.sim.staging.restore_state`)
and the arm is staged at the stand-off (:func:`~binpick.cell.sim.staging.teleport_tool`),
so an attempt costs about a second of simulated motion and the scene's single
capture serves all its attempts. Where to try comes from the cell's instance
masks (the collector's heuristic, not a label: success is decided by physics).

Layout (a binpick dataset the shared trainer reads, kind ``grasp``)::

    images/NNNNNN.png   RGB patch, ``patch_px`` square, centred on the grasp pixel
    labels/NNNNNN.json  {angle_bin, theta_rad, success, uv_px, part, scene, …}; written last
    labels.jsonl, manifest.json (counts: attempts, successes, skipped and why)

Resumable per attempt; the same seed gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.cell.sim.config import LIGHT_PRESETS, SimCellConfig, ToolGeometry
from binpick.control.jaw_grasp import (
    JawGraspConfig,
    closing_axis,
    grasp_and_lift,
    plan_jaw_grasp,
)
from binpick.errors import ConfigError, DatasetError
from binpick.perception.grasp_angles import angle_to_bin
from binpick.perception.grasp_patches import crop_patches, sample_grasp_points
from binpick.perception.grasp_pose import surface_point
from binpick.synth.writer import label_line

__all__ = ["GraspAttemptConfig", "JAW_PARTS", "KINECT_DEPTH_PX", "jaw_cell_config", "capture_grasp_attempts"]

FORMAT = "binpick-grasp-attempts/1"
CAMERA = "overhead"
JAW_PARTS: tuple[str, ...] = ("shaver_handle", "tin_can", "soap_bar")
"""The cell's parts for the parallel-jaw gripper: long and thin, round, boxy."""
Say = Callable[[str], None]


@dataclass(frozen=True)
class GraspAttemptConfig:
    """What the collection does.

    Attributes:
        n_attempts: grasp attempts to label (the paper's robot: tens of thousands; here thousands).
        attempts_per_scene: attempts from each settled bin (each from the same state).
        n_parts: parts per bin, drawn per scene (inclusive).
        min_visible_fraction: a part is tried only if at least this much of it is seen.
        margin_px: grasp pixels at least this far inside the contour.
        patch_px: side of the stored patch (overhead pixels; about 1 mm each at the bin).
        lights: cycled over the scenes.
        grasp: heights, speeds, the lift and the wait before the grip check.
        seed: every draw derives from it.
    """

    n_attempts: int = 3000
    attempts_per_scene: int = 25
    n_parts: tuple[int, int] = (3, 10)
    min_visible_fraction: float = 0.5
    margin_px: int = 1
    patch_px: int = 96
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    grasp: JawGraspConfig = field(default_factory=JawGraspConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_attempts < 1 or self.attempts_per_scene < 1 or self.patch_px < 8:
            raise ConfigError(f"n_attempts and attempts_per_scene must be >= 1 and patch_px >= 8, got "
                              f"{self.n_attempts}, {self.attempts_per_scene}, {self.patch_px}")
        lo, hi = self.n_parts
        if not 1 <= lo <= hi <= 30:
            raise ConfigError(f"n_parts must be (low, high) with 1 <= low <= high <= 30, got {self.n_parts}")
        if not 0.0 < self.min_visible_fraction <= 1.0:
            raise ConfigError(f"min_visible_fraction must be in (0, 1], got {self.min_visible_fraction}")
        bad = [x for x in self.lights if x not in LIGHT_PRESETS]
        if not self.lights or bad:
            raise ConfigError(f"lights must be some of {list(LIGHT_PRESETS)}, got {list(self.lights)}")


KINECT_DEPTH_PX = (320, 240)
"""The overhead camera's depth sensor in the jaw cell: half the colour resolution each way (the paper's
Kinect: 512 × 424 depth under 1920 × 1080 colour)."""


def jaw_cell_config(base: SimCellConfig | None = None, parts: tuple[str, ...] = JAW_PARTS,
                    depth_size_px: tuple[int, int] | None = KINECT_DEPTH_PX) -> SimCellConfig:
    """``base`` (default cell) with the parallel-jaw tool, ``parts``, and (unless None, or ``base``
    sets one) a separate overhead depth sensor of ``depth_size_px``, as the paper's Kinect."""
    base = base or SimCellConfig()
    tool = base.tool if base.tool.kind == "jaw" else dataclasses.replace(base.tool, kind="jaw")
    cameras = tuple(dataclasses.replace(c, depth_size_px=depth_size_px)
                    if c.name == CAMERA and c.depth_size_px is None and depth_size_px else c for c in base.cameras)
    return dataclasses.replace(base, tool=ToolGeometry(**dataclasses.asdict(tool)), parts=tuple(parts),
                               cameras=cameras)


def capture_grasp_attempts(out_dir: Path, cfg: GraspAttemptConfig = GraspAttemptConfig(),
                           cell_cfg: SimCellConfig | None = None, say: Say = lambda _m: None,
                           progress: Callable[[int, int], None] | None = None) -> Path:
    """Run and label ``cfg.n_attempts`` grasp attempts into ``out_dir``; returns it (resumable).

    Args:
        cell_cfg: the cell; its tool must be the jaw (:func:`jaw_cell_config` makes one).

    Raises:
        ConfigError: the cell's tool is not the jaw. DatasetError: ``out_dir`` holds another run.
    """
    from binpick.cell.sim.cell import SimCell

    ccfg = cell_cfg or jaw_cell_config()
    if ccfg.tool.kind != "jaw":
        raise ConfigError(f"grasp attempts need the parallel-jaw tool, the cell has {ccfg.tool.kind!r}: "
                          "use jaw_cell_config() or --set tool.kind=jaw")
    out = Path(out_dir)
    record = {"format": FORMAT, "version": __version__, "capture": dataclasses.asdict(cfg), "cell": ccfg.to_dict()}
    fingerprint = hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]
    _claim(out, fingerprint)
    n_scenes = -(-cfg.n_attempts // cfg.attempts_per_scene)
    plan = np.random.default_rng(np.random.SeedSequence([cfg.seed, 3]))
    counts = [int(plan.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)) for _ in range(n_scenes)]
    cells: dict[int, SimCell] = {}
    done = 0
    for s in range(n_scenes):
        todo = [i for i in range(s * cfg.attempts_per_scene, min((s + 1) * cfg.attempts_per_scene, cfg.n_attempts))
                if not (out / "labels" / f"{i:06d}.json").is_file()]
        if todo:
            if counts[s] not in cells:
                cells[counts[s]] = SimCell(dataclasses.replace(ccfg, n_parts=counts[s]))
            _run_scene(out, cells[counts[s]], cfg, s, todo)
        done = min((s + 1) * cfg.attempts_per_scene, cfg.n_attempts)
        if progress:
            progress(done, cfg.n_attempts)
    return _finish(out, cfg, record, fingerprint, say)


def _claim(out: Path, fingerprint: str) -> None:
    f = out / "fingerprint.json"
    if f.is_file() and json.loads(f.read_text()).get("fingerprint") != fingerprint:
        raise DatasetError(f"{out} holds grasp attempts of another configuration: use a new folder or delete it")
    for sub in ("images", "labels"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    write_json_atomic(f, {"fingerprint": fingerprint})


def _run_scene(out: Path, cell, cfg: GraspAttemptConfig, s: int, todo: list[int]) -> None:
    """Settle scene ``s``, capture it once, then run each attempt in ``todo`` from that state."""
    from binpick.cell.sim.lights import apply_light_preset
    from binpick.cell.sim.staging import reseed_sensor_noise, restore_state, save_state

    seed = 2_000_000 * (cfg.seed + 1) + s  # far from the episode seeds a run or a bench uses
    cell.reset(seed)
    apply_light_preset(cell.model, cfg.lights[s % len(cfg.lights)], np.random.default_rng([cfg.seed, 5, s]))
    reseed_sensor_noise(cell, seed)
    frame = cell.capture(CAMERA)
    vis, ids = cell.visibility(CAMERA)
    names = {p.id: p.name for p in cell.part_states()}
    candidates = sorted(pid for pid, v in vis.items() if v.visible_fraction >= cfg.min_visible_fraction
                        and np.count_nonzero(ids == pid) > 20)
    state = save_state(cell)
    floor = cell.config.bin.floor_thickness_m
    for i in todo:
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 4, i]))
        label = {"scene": s, "attempt": i, "light": cfg.lights[s % len(cfg.lights)]}
        if not candidates:
            _write(out, i, None, {**label, "skipped": "no_visible_part"})
            continue
        pid = int(candidates[int(rng.integers(len(candidates)))])
        uv = sample_grasp_points("contour", 1, rng, ids.shape, mask=ids == pid, margin_px=cfg.margin_px)[0]
        theta = float(rng.uniform(0.0, np.pi))
        label.update(part=names[pid], part_id=pid, uv_px=[float(uv[0]), float(uv[1])], theta_rad=theta,
                     angle_bin=int(angle_to_bin(theta)))
        patch = crop_patches(frame.rgb, uv[None], cfg.patch_px)[0]
        point = surface_point(frame, uv)
        if point is None:
            _write(out, i, patch, {**label, "skipped": "no_depth"})
            continue
        restore_state(cell, state)
        closing = closing_axis(theta, uv, frame.intrinsics, frame.T_base_camera, point)
        grasp = plan_jaw_grasp(cell, point, frame.T_base_camera[:3, 2], closing, floor, cfg.grasp)
        if grasp is None:
            _write(out, i, patch, {**label, "skipped": "unreachable"})
            continue
        outcome = _attempt(cell, grasp, cfg.grasp)
        _write(out, i, patch, {**label, "success": int(outcome.success), "reason": outcome.reason,
                                "surface_m": [round(float(c), 6) for c in point]})


def _attempt(cell, grasp, cfg: JawGraspConfig):
    """Stage the arm at the stand-off (no transit: the scene was restored), then grasp and lift."""
    from binpick.cell.sim.staging import teleport_tool
    from binpick.control.suction_pick import PickOutcome

    if teleport_tool(cell, grasp.T_pre) is None:
        return PickOutcome(False, "unreachable: no collision-free arm pose at the stand-off", 0.0)
    return grasp_and_lift(cell, grasp, cfg)


def _write(out: Path, i: int, patch: np.ndarray | None, label: dict) -> None:
    stem = f"{i:06d}"
    if patch is not None and "skipped" not in label:
        write_png_atomic(out / "images" / f"{stem}.png", patch)
        label = {"file": f"images/{stem}.png", **label}
    write_json_atomic(out / "labels" / f"{stem}.json", label)


def _finish(out: Path, cfg: GraspAttemptConfig, record: dict, fingerprint: str, say: Say) -> Path:
    labels = [json.loads((out / "labels" / f"{i:06d}.json").read_text()) for i in range(cfg.n_attempts)]
    tried = [lb for lb in labels if "skipped" not in lb]
    if not tried:
        raise DatasetError(f"none of the {cfg.n_attempts} attempts in {out} could be tried (all skipped): "
                           "check that the bin holds parts the jaw reaches")
    skipped: dict[str, int] = {}
    for lb in labels:
        if "skipped" in lb:
            skipped[lb["skipped"]] = skipped.get(lb["skipped"], 0) + 1
    write_bytes_atomic(out / "labels.jsonl", b"".join(label_line(lb) for lb in tried))
    successes = sum(lb["success"] for lb in tried)
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fingerprint, "complete": True, "kind": "grasp", "n_samples": len(tried),
        "attempts": cfg.n_attempts, "successes": successes, "skipped": skipped,
        "label_fields": {"angle_bin": "tried 10-degree bin (grasp_angles)", "success": "grip check after the lift",
                         "theta_rad": "tried angle, image frame, from +u towards +v", "uv_px": "grasp pixel"}})
    say(f"{len(tried)} labelled grasp attempts ({successes} held, {sum(skipped.values())} skipped: {skipped}) "
        f"in {out}")
    return out
