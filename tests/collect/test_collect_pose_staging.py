"""Staging seed 001's placements: the resting pose, the drawn placement, the neighbours."""

import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.pose_config import PoseCaptureConfig
from binpick.collect.pose_staging import (
    PoseScene,
    grasp_point_part,
    resting_pose,
    stage_placement,
)
from binpick.geometry.transforms import rotation_about_axis, transform_points
from binpick.wiring.sim import pose_cell_config, sim_workcell


def test_resting_pose_puts_the_lowest_vertex_on_the_floor():
    verts = np.array([[-0.01, -0.02, -0.005], [0.01, 0.02, 0.005], [0.01, -0.02, 0.005], [-0.01, 0.02, -0.005]])
    R = rotation_about_axis(np.array([1.0, 0.0, 0.0]), 0.4)
    T = resting_pose(verts, R, (0.3, -0.1), 0.01)
    pts = transform_points(T, verts)
    assert pts[:, 2].min() == pytest.approx(0.01) and T[:2, 3] == pytest.approx([0.3, -0.1])
    np.testing.assert_array_equal(grasp_point_part(verts), [0.0, 0.0, 0.005])


def test_a_placement_is_a_function_of_the_seed_and_its_index_and_keeps_neighbours_clear():
    cfg = PoseCaptureConfig(neighbours=(3, 3), flat_fraction=0.0, prop_share=0.0, seed=3)
    wc = sim_workcell(pose_cell_config(SimCellConfig(), n_parts=4))
    wc.stager.new_bin(0, 4)
    verts = wc.labels.part_vertices(1)
    scene = PoseScene(1, (2, 3, 4), verts, wc.cell.describe().bin)
    a = stage_placement(wc.stager, scene, cfg, 7)
    poses_a = {s.id: s.T_world_part for s in wc.labels.part_states()}
    stage_placement(wc.stager, scene, cfg, 2)
    b = stage_placement(wc.stager, scene, cfg, 7)
    np.testing.assert_array_equal(a.T_base_part, b.T_base_part)
    assert a.light == b.light == cfg.lights[7 % 3] and 0 < a.incline_deg <= 29
    radius = float(np.linalg.norm(verts[:, :2], axis=1).max())
    placed = [pid for pid in (2, 3, 4) if pid in wc.stager.part_ids()]
    assert placed, "at least one neighbour fits around the part"
    for s in wc.labels.part_states():
        np.testing.assert_allclose(s.T_world_part, poses_a[s.id], atol=1e-9)  # exactly as staged, no physics
        if s.id in placed:
            assert np.linalg.norm(s.T_world_part[:2, 3] - a.T_base_part[:2, 3]) >= 1.2 * radius
            assert wc.cell.describe().bin.contains_xy(s.T_world_part[:3, 3])[0]
