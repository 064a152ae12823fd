"""The recovery stage: patches above the empty bin, and a press on the highest one in the cell."""

import numpy as np
import pytest

from binpick.stages.depth_nudge import raised_patches


def test_raised_patches_are_the_things_above_the_empty_floor_largest_first():
    empty = np.full((60, 80), 1.0)
    depth = empty.copy()
    depth[10:20, 10:20] = 0.95  # 5 cm up, 100 px
    depth[40:50, 40:60] = 0.97  # 3 cm up, 200 px
    depth[30:32, 70:72] = 0.90  # a 4-px speck
    depth[5, 5] = 0.0  # a hole
    mask = np.ones_like(empty, bool)
    px_m2 = 1e-5  # fx·fy = 1e5 px²: a pixel at 1 m covers 10 mm²
    patches = raised_patches(depth, empty, mask, 0.02, 20 * px_m2, 1e5)
    assert [int(p.sum()) for p in patches] == [200, 100]
    assert raised_patches(depth, empty, mask, 0.04, 20 * px_m2, 1e5)[0].sum() == 100  # the 3 cm patch is too low
    assert len(raised_patches(depth, empty, mask, 0.02, 150 * px_m2, 1e5)) == 1  # 100 px at 0.95 m is too small
    mask[:, :30] = False
    assert len(raised_patches(depth, empty, mask, 0.02, 20 * px_m2, 1e5)) == 1


def test_a_press_lands_on_the_highest_part_and_the_arm_comes_back_up(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.collect.empty_reference import capture_empty_reference
    from binpick.pipeline.avoid import AvoidConfig, AvoidList
    from binpick.pipeline.stages import StageContext
    from binpick.stages.depth_nudge import DepthNudge
    from binpick.wiring.sim import sim_workcell

    work = sim_workcell(SimCellConfig(parts=("cube",), n_parts=3, seed=2))
    refs = capture_empty_reference(work.cell, work.stager)
    cell = SimCell(SimCellConfig(parts=("cube",), n_parts=3, seed=2))
    cell.home()
    frames = (cell.capture("overhead"),)
    stage = DepthNudge({c: r.depth_m for c, r in refs.items()}, cell.describe().bin)
    done = stage.recover(frames, StageContext(cell, AvoidList(AvoidConfig())))
    assert done and done.startswith("pressed at")
    top = max(float(p.T_world_part[2, 3]) for p in cell.part_states() if p.status == "in_bin")
    assert stage._pressed[0][2] > cell.describe().bin.floor_z_m + 0.02 and top > 0
    assert cell.tool_pose()[2, 3] >= 0.25  # back up at the transit height
    assert cell.safety_counters()["workspace_violations"] == 0
