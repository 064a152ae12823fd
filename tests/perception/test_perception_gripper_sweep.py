"""The suction tool swept along a path against scene points (base frame, z up, metres)."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.geometry.transforms import R_TOOL_DOWN, make_T
from binpick.perception.gripper_sweep import suction_tool_capsules, sweep_poses, swept_hits

PARAMS = {"cup_radius_m": 0.015, "cup_height_m": 0.012, "rod_radius_m": 0.008, "lip_offset_m": 0.235,
          "camera_offset_m": 0.045, "stereo_baseline_m": 0.15}


def _floor(z=0.0, half=0.2, step=0.004):
    g = np.arange(-half, half, step)
    x, y = np.meshgrid(g, g)
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def test_the_tool_is_the_cup_the_rod_and_the_camera_bar():
    caps = {c.name: c for c in suction_tool_capsules(PARAMS)}
    assert set(caps) == {"cup", "rod", "camera bar"}
    assert caps["rod"].b_m == (0.0, 0.0, -0.235) and caps["camera bar"].a_m == pytest.approx((-0.075, 0.0, -0.19))
    assert [c.name for c in suction_tool_capsules({"cup_radius_m": 0.01})] == ["cup"]


def test_poses_along_a_path_are_at_most_a_step_apart():
    T0, T1 = make_T(R_TOOL_DOWN, [0, 0, 0.1]), make_T(R_TOOL_DOWN, [0, 0, 0.0])
    poses = sweep_poses([T0, T1], 0.01)
    assert len(poses) == 11 and poses[-1][2, 3] == pytest.approx(0.0)
    assert max(abs(a[2, 3] - b[2, 3]) for a, b in zip(poses, poses[1:])) <= 0.01 + 1e-12


def test_a_straight_down_pick_on_an_open_floor_is_clear_and_a_tall_neighbour_is_not():
    caps = suction_tool_capsules(PARAMS)
    down = sweep_poses([make_T(R_TOOL_DOWN, [0, 0, 0.08]), make_T(R_TOOL_DOWN, [0, 0, 0.0])])
    assert swept_hits(_floor(), down, caps) == {}  # the floor the cup lands on is never a hit
    post = np.array([[0.02 + dx, dy, z] for dx in (0, 0.003) for dy in (-0.003, 0, 0.003) for z in (0.03, 0.05, 0.07)])
    hits = swept_hits(np.vstack([_floor(), post]), down, caps)
    assert hits.get("cup", 0) + hits.get("rod", 0) == 0  # 20 mm off the axis, clear of cup and rod
    post_near = post - [0.012, 0, 0]  # 8 mm off the axis: the rod's 8 mm radius, less noise, and the cup
    assert sum(swept_hits(np.vstack([_floor(), post_near]), down, caps).values()) > 0
    bar = np.array([[0.07, 0.0, 0.19 + dz] for dz in (-0.005, 0.0, 0.005)])  # where the camera bar's end goes
    assert swept_hits(bar, down, caps).get("camera bar", 0) == 3
