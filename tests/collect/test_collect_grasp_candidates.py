"""Where grasps are tried: from the label source's masks, or from the depth image alone, and the draw."""

import dataclasses

import numpy as np
import pytest

from binpick.collect.grasp_candidates import (
    draw_grasp,
    targets_from_depth,
    targets_from_labels,
)
from binpick.collect.grasp_config import CAMERA, GraspAttemptConfig
from binpick.wiring.sim import JAW_PARTS, jaw_cell_config, sim_workcell


@pytest.fixture(scope="module")
def shot():
    """A settled bin of four jaw parts, the overhead frame (a separate, half-resolution depth sensor)."""
    wc = sim_workcell(dataclasses.replace(jaw_cell_config(), n_parts=4, seed=7))
    wc.cell.home()
    return wc, wc.cell.capture(CAMERA)


def test_the_depth_regions_are_the_parts(shot):
    wc, frame = shot
    assert frame.depth_m.shape == (240, 320)
    by_labels = targets_from_labels(wc.labels, 0.5)
    by_depth = targets_from_depth(frame, wc.cell.describe().bin)
    assert set(by_labels.names.values()) <= set(JAW_PARTS) and set(by_depth.names.values()) == {None}
    assert len(by_depth.candidates) == len(by_labels.candidates) == 4
    for k in by_depth.candidates:  # each region lies on one part, and covers most of it
        region = by_depth.instances == k
        ids, n = np.unique(by_labels.instances[region], return_counts=True)
        part = int(ids[np.argmax(n)])
        assert part > 0 and n.max() > 0.95 * region.sum()
        assert region.sum() > 0.8 * np.sum(by_labels.instances == part)


def test_a_draw_is_seeded_and_inside_its_region(shot):
    wc, frame = shot
    targets = targets_from_labels(wc.labels, 0.5)
    cfg = GraspAttemptConfig(patch_px=32, margin_px=2)
    a = draw_grasp(np.random.default_rng(1), targets, frame, cfg)
    b = draw_grasp(np.random.default_rng(1), targets, frame, cfg)
    assert a.fields == b.fields and a.patch.shape == (32, 32, 3)
    u, v = (int(c) for c in a.uv_px)
    assert targets.instances[v, u] == a.fields["part_id"] and a.fields["part"] in JAW_PARTS
    assert 0 <= a.theta_rad < np.pi and a.point_m is not None
    b_ = wc.cell.describe().bin
    assert b_.contains_xy(a.point_m)[0] and b_.floor_z_m < a.point_m[2] < b_.floor_z_m + 0.1
    empty = dataclasses.replace(targets, candidates=())
    assert draw_grasp(np.random.default_rng(1), empty, frame, cfg) is None
