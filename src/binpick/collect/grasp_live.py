"""Grasp attempts on a live bin (a real cell, no stager): through the Cell alone, a held part put back.

A robot cannot put the world back, so every attempt sees the bin as the last
one left it: the arm goes home (out of the overhead view), the camera shoots,
a grasp is drawn (:mod:`binpick.collect.grasp_candidates`: from the labels
where there are some, else from the depth image), the arm reaches its
stand-off through the transit height, grasps and lifts
(:func:`~binpick.control.jaw_grasp.grasp_and_lift`), and the grip sensor
(``cell.grip_held()``) labels it. A held part is released back over the bin,
at a drawn spot (so that the bin keeps changing), and the arm rises again.

Frames and units: base frame, metres, seconds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.cell.interface import Cell
from binpick.collect.grasp_candidates import (
    draw_and_plan,
    targets_from_depth,
    targets_from_labels,
)
from binpick.collect.grasp_config import CAMERA, GraspAttemptConfig
from binpick.collect.workcell import Workcell
from binpick.control.jaw_grasp import (
    JawGrasp,
    JawGraspConfig,
    grasp_and_lift,
    move_to_stand_off,
)
from binpick.control.suction_pick import PickOutcome, lift_to_transit
from binpick.errors import CellError

__all__ = ["RELEASE_STREAM", "WriteAttempt", "release_over_bin", "run_live_attempts"]

RELEASE_STREAM = 6  # the random stream of where held parts are let go
_RELEASE_WALL_M = 0.06  # released parts fall this far inside the walls at least

WriteAttempt = Callable[[int, np.ndarray | None, dict], None]
"""``write(i, patch, label)``: store attempt ``i`` (the patch only when it was tried)."""


def run_live_attempts(workcell: Workcell, cfg: GraspAttemptConfig, s: int, todo: list[int],
                      write: WriteAttempt) -> None:
    """Run the attempts ``todo`` of scene ``s`` on the bin as it is, each from its own fresh look at it."""
    cell = workcell.cell
    floor = cell.describe().bin.floor_z_m
    for i in todo:
        rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 4, i]))
        label = {"scene": s, "attempt": i, "light": None}
        cell.home()
        frame = cell.capture(CAMERA)
        if workcell.labels is not None:
            targets = targets_from_labels(workcell.labels, cfg.min_visible_fraction)
        else:
            targets = targets_from_depth(frame, cell.describe().bin)
        planned = draw_and_plan(i, rng, targets, frame, cfg, cell, floor, label, write)
        if planned is None:
            continue
        drawn, grasp = planned
        outcome = _attempt(cell, grasp, cfg.grasp)
        release_over_bin(cell, cfg.grasp, np.random.default_rng(np.random.SeedSequence([cfg.seed, RELEASE_STREAM, i])),
                         outcome.success)
        write(i, drawn.patch, {**label, "success": int(outcome.success), "reason": outcome.reason,
                               "surface_m": [round(float(c), 6) for c in drawn.point_m]})


def _attempt(cell: Cell, grasp: JawGrasp, cfg: JawGraspConfig) -> PickOutcome:
    """To the stand-off through the transit height, then grasp and lift (the grip check labels it)."""
    try:
        move_to_stand_off(cell, grasp, cfg)
    except CellError as e:
        return PickOutcome(False, f"motion_failed: {e}", 0.0)
    return grasp_and_lift(cell, grasp, cfg)


def release_over_bin(cell: Cell, cfg: JawGraspConfig, rng: np.random.Generator, held: bool) -> None:
    """Let go of what the jaws hold back into the bin: when ``held``, first over a spot drawn from ``rng``
    inside the bin (:data:`_RELEASE_WALL_M` from its walls) at the transit height, if the arm reaches it
    (else where it is, over the bin); then open, wait ``release_wait_s`` and rise (best effort: home)."""
    b = cell.describe().bin
    try:
        lift_to_transit(cell, cfg)  # type: ignore[arg-type]
        if held:
            room = np.maximum(np.asarray(b.inner_size_m, float) / 2 - _RELEASE_WALL_M, 0.0)
            T = cell.tool_pose()
            T[:2, 3] = np.asarray(b.center_xy_m, float) + rng.uniform(-1.0, 1.0, 2) * room
            T[2, 3] = max(cfg.transit_z_m, T[2, 3])
            T = cell.reachable_tool_pose(T, yaw_search=True)
            if T is not None:
                cell.move_tool(T, cfg.transit_speed_m_s)
        cell.open_jaws()
        cell.wait(cfg.release_wait_s)
    except CellError:
        for step in (cell.open_jaws, cell.home):
            try:
                step()
            except CellError:
                continue
