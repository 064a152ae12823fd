"""Scan views over cluttered bins: the drawn camera pose, the staged scene, the detections' boxes."""

import numpy as np

from binpick.cell.description import BinRegion
from binpick.cell.sim.config import SimCellConfig
from binpick.collect.scan_views import (
    detected_boxes,
    scan_camera_pose,
    scan_scene,
    scene_seed,
)
from binpick.wiring.sim import pose_cell_config, sim_workcell

BIN = BinRegion((0.45, 0.0), (0.5, 0.4), 0.01, 0.15)


def test_scan_views_look_down_at_the_floor_near_the_centre():
    rng = np.random.default_rng(0)
    for _ in range(20):
        T = scan_camera_pose(BIN, rng, (0.4, 0.6), 15.0, (0.1, 0.07))
        z = T[:3, 2]
        assert np.degrees(np.arccos(-z[2])) <= 15.0 + 1e-9
        hit = T[:3, 3] + z * (BIN.floor_z_m - T[2, 3]) / z[2]  # where the optical axis meets the floor
        assert abs(hit[0] - 0.45) <= 0.1 + 1e-9 and abs(hit[1]) <= 0.07 + 1e-9
        assert 0.4 - 1e-9 <= T[2, 3] - BIN.floor_z_m <= 0.6 + 1e-9
    assert scene_seed(0, 1, 2) == scene_seed(0, 1, 2) != scene_seed(0, 1, 3) and scene_seed(0, 1, 2) >= 10_000_000


def test_a_scan_scene_is_seeded_and_its_boxes_are_of_visible_parts():
    wc = sim_workcell(pose_cell_config(SimCellConfig(), n_parts=6))
    a = scan_scene(wc, 11, 6, 0, 7, 0, "strong", (0.45, 0.6), 10.0, (0.05, 0.05))
    b = scan_scene(wc, 11, 6, 0, 7, 0, "strong", (0.45, 0.6), 10.0, (0.05, 0.05))
    np.testing.assert_array_equal(a.frame.rgb, b.frame.rgb)
    np.testing.assert_array_equal(a.instances, b.instances)
    boxes = detected_boxes(a.instances, a.visibility, 0.5, 2, 1.1)
    assert boxes and set(boxes) <= set(a.visibility)
    for pid, (x, y, w, h) in boxes.items():
        assert w == h and a.visibility[pid].visible_fraction >= 0.5
        cols = np.nonzero((a.instances == pid).any(axis=0))[0]
        assert x <= cols.min() and cols.max() < x + w
    assert len(detected_boxes(a.instances, a.visibility, 0.0, 0, 1.0)) >= len(boxes)
