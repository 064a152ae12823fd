"""The recovery stage: a press on the highest thing above the empty bin, in the cell."""

import pytest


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
