"""Seed 003 §III-B's self-supervised grasp data: the cell's own grasp attempts, labelled by its grip sensor.

For every attempt the cell, with the parallel-jaw tool, shows a cluttered bin
to the overhead RGB-D camera; a grasp point is drawn inside one part's region
with a random angle (:mod:`binpick.collect.grasp_candidates`); its 3-D position
comes from the depth image; the arm descends, closes, lifts and the grip check
(the paper's pressure sensor, ``cell.grip_held()``) labels the attempt. The
patch centred on the grasp point and the tried angle bin are stored with the
label; no human labels anywhere.

With a stager, unlike a robot, the world is put back: every attempt of a scene
starts from the same settled bin (:meth:`~binpick.collect.stager.Stager.restore_scene`)
and the arm is staged at the stand-off (:meth:`~binpick.collect.stager.Stager.pose_tool`),
so an attempt costs about a second of simulated motion and the scene's single
capture serves all its attempts. Without one (a real cell), the attempts run on
the live bin through the Cell alone (:mod:`binpick.collect.grasp_live`).

Layout (a binpick dataset the shared trainer reads, kind ``grasp``)::

    images/NNNNNN.png   RGB patch, ``patch_px`` square, centred on the grasp pixel
    labels/NNNNNN.json  {angle_bin, theta_rad, success, uv_px, part, scene, …}; written last
    labels.jsonl, manifest.json (counts: attempts, successes, skipped and why)

Resumable per attempt; with a stager the same seed gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.collect.grasp_candidates import draw_and_plan, targets_from_labels
from binpick.collect.grasp_config import CAMERA, GraspAttemptConfig
from binpick.collect.grasp_live import WriteAttempt, run_live_attempts
from binpick.collect.records import (
    Progress,
    Say,
    cell_record,
    check_lights,
    claim_folder,
    fingerprint,
)
from binpick.collect.workcell import Workcell
from binpick.control.jaw_grasp import JawGrasp, JawGraspConfig, grasp_and_lift
from binpick.control.suction_pick import PickOutcome
from binpick.errors import ConfigError, DatasetError
from binpick.synth.writer import label_line

__all__ = ["CAMERA", "FORMAT", "GraspAttemptConfig", "capture_grasp_attempts"]

FORMAT = "binpick-grasp-attempts/1"
_LABEL_FIELDS = {"angle_bin": "tried 10-degree bin (grasp_angles)", "success": "grip check after the lift",
                 "theta_rad": "tried angle, image frame, from +u towards +v", "uv_px": "grasp pixel"}


def capture_grasp_attempts(out_dir: Path, workcell: Workcell, cfg: GraspAttemptConfig = GraspAttemptConfig(),
                           say: Say = lambda _m: None, progress: Progress | None = None) -> Path:
    """Run and label ``cfg.n_attempts`` grasp attempts into ``out_dir``; returns it (resumable).

    Args:
        out_dir: dataset folder (created; a partial run of the same configuration resumes).
        workcell: the cell, with the parallel-jaw tool; with a stager (and labels: where to try) each
            scene is a fresh bin of drawn ``n_parts`` under a light, its attempts from the same saved
            state; without one the attempts run on the bin as it is.
        cfg: what to do.
        say, progress: messages; ``progress(done, total)`` after each scene.

    Raises:
        ConfigError: the cell's tool is not the jaw; a stager without labels; a light the stager lacks.
        DatasetError: ``out_dir`` holds another run's attempts, or none could be tried.
    """
    cell, stager = workcell.cell, workcell.stager
    if cell.tool_kind != "jaw":
        raise ConfigError(f"grasp attempts need the parallel-jaw tool, the cell has {cell.tool_kind!r}: configure "
                          "the cell's tool.kind as \"jaw\" (binpick.wiring.sim.jaw_cell_config makes such a cell)")
    if stager is not None:
        workcell.need_labels("choosing grasps in a staged scene")
        check_lights(cfg.lights, stager.light_presets)
    out = Path(out_dir)
    record = {"format": FORMAT, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": cell_record(workcell)}
    fp = fingerprint(record)
    claim_folder(out, fp, ("images", "labels"), what="grasp attempts")
    n_scenes = -(-cfg.n_attempts // cfg.attempts_per_scene)
    plan = np.random.default_rng(np.random.SeedSequence([cfg.seed, 3]))
    counts = [int(plan.integers(cfg.n_parts[0], cfg.n_parts[1] + 1)) for _ in range(n_scenes)]

    def write(i: int, patch: np.ndarray | None, label: dict) -> None:
        _write(out, i, patch, label)

    for s in range(n_scenes):
        todo = [i for i in range(s * cfg.attempts_per_scene, min((s + 1) * cfg.attempts_per_scene, cfg.n_attempts))
                if not (out / "labels" / f"{i:06d}.json").is_file()]
        if todo and stager is not None:
            _run_staged_scene(workcell, cfg, s, counts[s], todo, write)
        elif todo:
            run_live_attempts(workcell, cfg, s, todo, write)
        if progress:
            progress(min((s + 1) * cfg.attempts_per_scene, cfg.n_attempts), cfg.n_attempts)
    return _finish(out, cfg, record, fp, say)


def _run_staged_scene(workcell: Workcell, cfg: GraspAttemptConfig, s: int, n_parts: int, todo: list[int],
                      write: WriteAttempt) -> None:
    """Settle scene ``s``, capture it once, then run each attempt in ``todo`` from that state."""
    cell, stager = workcell.cell, workcell.stager
    seed = 2_000_000 * (cfg.seed + 1) + s  # far from the episode seeds a run or a bench uses
    light = cfg.lights[s % len(cfg.lights)]
    stager.new_bin(seed, n_parts)
    stager.set_light(light, [cfg.seed, 5, s])
    stager.reseed_noise(seed)
    frame = cell.capture(CAMERA)
    targets = targets_from_labels(workcell.labels, cfg.min_visible_fraction)
    state = stager.save_scene()
    floor = cell.describe().bin.floor_z_m
    for i in todo:
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 4, i]))
        label = {"scene": s, "attempt": i, "light": light}
        planned = draw_and_plan(i, rng, targets, frame, cfg, cell, floor, label, write,
                                lambda: stager.restore_scene(state))
        if planned is None:
            continue
        drawn, grasp = planned
        outcome = _staged_attempt(workcell, grasp, cfg.grasp)
        write(i, drawn.patch, {**label, "success": int(outcome.success), "reason": outcome.reason,
                               "surface_m": [round(float(c), 6) for c in drawn.point_m]})


def _staged_attempt(workcell: Workcell, grasp: JawGrasp, cfg: JawGraspConfig) -> PickOutcome:
    """Stage the arm at the stand-off (no transit: the scene was restored), then grasp and lift."""
    if not workcell.stager.pose_tool(grasp.T_pre):
        return PickOutcome(False, "unreachable: no collision-free arm pose at the stand-off", 0.0)
    return grasp_and_lift(workcell.cell, grasp, cfg)


def _write(out: Path, i: int, patch: np.ndarray | None, label: dict) -> None:
    """Attempt ``i``'s patch (only when it was tried), then its label (the resume marker)."""
    stem = f"{i:06d}"
    if patch is not None and "skipped" not in label:
        write_png_atomic(out / "images" / f"{stem}.png", patch)
        label = {"file": f"images/{stem}.png", **label}
    write_json_atomic(out / "labels" / f"{stem}.json", label)


def _finish(out: Path, cfg: GraspAttemptConfig, record: dict, fp: str, say: Say) -> Path:
    """``labels.jsonl`` of the tried attempts and the manifest with the counts."""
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
        **record, "fingerprint": fp, "complete": True, "kind": "grasp", "n_samples": len(tried),
        "attempts": cfg.n_attempts, "successes": successes, "skipped": skipped, "label_fields": _LABEL_FIELDS})
    say(f"{len(tried)} labelled grasp attempts ({successes} held, {sum(skipped.values())} skipped: {skipped}) "
        f"in {out}")
    return out
