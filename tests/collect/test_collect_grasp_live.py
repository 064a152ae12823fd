"""Grasp attempts on a live bin through the Cell alone: each from a fresh look, held parts put back."""

import dataclasses

import numpy as np

from binpick.collect.grasp_config import GraspAttemptConfig
from binpick.collect.grasp_live import release_over_bin, run_live_attempts
from binpick.collect.workcell import Workcell
from binpick.control.jaw_grasp import JawGraspConfig
from binpick.geometry.transforms import R_TOOL_DOWN, make_T
from binpick.wiring.sim import jaw_cell_config, sim_workcell


def test_live_attempts_are_labelled_by_the_grip_sensor_and_leave_the_bin_full():
    wc = sim_workcell(dataclasses.replace(jaw_cell_config(), n_parts=4, seed=7))
    written = {}
    run_live_attempts(Workcell(wc.cell), GraspAttemptConfig(patch_px=32, seed=3), 0, [0, 1, 2],
                      lambda i, patch, label: written.__setitem__(i, (patch, label)))
    assert sorted(written) == [0, 1, 2]
    tried = [lb for _, lb in written.values() if "skipped" not in lb]
    assert tried and all(lb["light"] is None and lb["success"] == (lb["reason"] == "held") for lb in tried)
    assert all(p.shape == (32, 32, 3) for p, lb in written.values() if "skipped" not in lb)
    assert all(s.status == "in_bin" for s in wc.labels.part_states())
    assert not wc.cell.grip_held()


def test_release_puts_the_tool_over_the_bin_and_opens():
    wc = sim_workcell(dataclasses.replace(jaw_cell_config(), n_parts=0))
    cell, cfg = wc.cell, JawGraspConfig()
    cell.move_tool(make_T(R_TOOL_DOWN, np.r_[cell.describe().bin.center_xy_m, 0.3]))
    cell.close_jaws()
    release_over_bin(cell, cfg, np.random.default_rng(0), held=True)
    T = cell.tool_pose()
    assert cell.describe().bin.contains_xy(T[:3, 3], 0.05)[0] and T[2, 3] >= cfg.transit_z_m - 0.01
    assert cell.jaw_opening_m() > 0.08
