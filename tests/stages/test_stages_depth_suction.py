"""The zero-training perceive stage on synthetic overhead frames: a camera 1 m above a bin floor, looking
straight down, boxes on the floor (base frame z up, metres)."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.cell.description import BinRegion
from binpick.cell.interface import Frame
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics
from binpick.perception.depth_segments import DepthSegmentConfig
from binpick.perception.suction_seal import SealConfig
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.stages import StageContext
from binpick.stages.depth_suction import HEIGHT_BAND_M, DepthSuction

BIN = BinRegion((0.0, 0.0), (0.5, 0.4), 0.0, 0.15)
T_BASE_CAMERA = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 1.0], [0, 0, 0, 1.0]])


def _frame(boxes, tilt_deg: float = 0.0, noise_m: float = 0.0) -> Frame:
    """Boxes ``(x, y, size, height)`` (metres, base frame), their tops tilted by ``tilt_deg`` about x."""
    intr = CameraIntrinsics(480, 360, 450.0, 450.0, 239.5, 179.5)
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    rx, ry = (u - intr.cx) / intr.fx, -(v - intr.cy) / intr.fy  # base-frame x, y per metre down
    depth = np.ones((intr.height, intr.width))
    slope = np.tan(np.radians(tilt_deg))
    for x, y, size, h in boxes:
        # the top z = h + slope * (Y - y); along a ray Y = ry * (1 - z): solve for z
        z = (h + slope * (ry - y)) / (1 + slope * ry)
        X, Y = rx * (1 - z), ry * (1 - z)
        inside = (np.abs(X - x) < size / 2) & (np.abs(Y - y) < size / 2)
        depth = np.where(inside, np.minimum(depth, 1 - z), depth)
    if noise_m:
        depth = depth + np.random.default_rng(0).normal(0.0, noise_m, depth.shape)
    return Frame("overhead", np.zeros((intr.height, intr.width, 3), np.uint8), depth.astype(np.float32), intr,
                 T_BASE_CAMERA, 0.0)


def _stage(**kw) -> DepthSuction:
    return DepthSuction(DepthSegmentConfig(), SealConfig(sites_per_segment=3, min_score=0.05), BIN, **kw)


def test_the_highest_part_comes_first():
    frame = _frame([(-0.1, 0.0, 0.08, 0.03), (0.1, 0.0, 0.08, 0.06)])
    cands = _stage().perceive([frame], StageContext(None, AvoidList(AvoidConfig())))
    assert cands and cands[0].point_base_m[2] == pytest.approx(0.06, abs=0.004)
    assert cands[-1].point_base_m[2] == pytest.approx(0.03, abs=0.004)


def test_within_a_tilted_part_the_seal_orders_the_sites_not_their_height():
    # a face tilted 8 degrees, its middle on a height band's edge: its sites lie in two bands by their own height
    frame = _frame([(0.0, 0.0, 0.10, 0.045)], tilt_deg=8.0, noise_m=0.0008)
    cands = _stage().perceive([frame], StageContext(None, AvoidList(AvoidConfig())))
    assert len(cands) >= 2
    assert len({round(float(c.point_base_m[2]) / HEIGHT_BAND_M) for c in cands}) >= 2  # the case in point
    scores = [c.score for c in cands]
    assert scores == sorted(scores, reverse=True)


def test_a_pick_whose_tool_would_hit_a_tall_neighbour_is_rejected_and_an_open_one_kept():
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.control.suction_pick import SuctionPickConfig
    from binpick.perception.gripper_sweep import suction_tool_capsules
    from binpick.pipeline.candidate import Candidate
    from binpick.pipeline.stages import Rejection
    from binpick.stages.depth_suction import SCENE_KEY, SCENE_LABELS_KEY
    from binpick.stages.gripper_clearance import GripperClearance

    cell = SimCell(SimCellConfig(parts=("cube",), n_parts=1, seed=0))
    b = cell.describe().bin
    site = np.r_[b.center_xy_m, b.floor_z_m + 0.02]
    g = np.arange(-0.1, 0.1, 0.004)
    x, y = np.meshgrid(g, g)
    floor = np.column_stack([x.ravel() + site[0], y.ravel() + site[1], np.full(x.size, b.floor_z_m)])
    top = floor[np.linalg.norm(floor[:, :2] - site[:2], axis=1) < 0.02] + [0, 0, 0.02]
    post = np.array([[site[0] + 0.01 + dx, site[1] + dy, z] for dx in (0, 0.002) for dy in (-0.002, 0.002)
                     for z in np.arange(0.03, 0.12, 0.01)])
    stage = GripperClearance(suction_tool_capsules(cell.describe().tool.params), SuctionPickConfig())
    ctx = StageContext(cell, AvoidList(AvoidConfig()))

    def cand(points, labels):
        return Candidate.suction(site, None, "depth_suction", extras={SCENE_KEY: points, SCENE_LABELS_KEY: labels,
                                                                       "segment": 1})
    open_scene = np.vstack([floor, top])
    kept = stage.refine(cand(open_scene, np.r_[np.zeros(len(floor), int), np.ones(len(top), int)]), ctx)
    assert isinstance(kept, Candidate) and kept.extras["swept_clear"]
    busy = np.vstack([open_scene, post])
    labels = np.r_[np.zeros(len(floor), int), np.ones(len(top), int), np.full(len(post), 2)]
    no = stage.refine(cand(busy, labels), ctx)
    assert isinstance(no, Rejection) and no.reason.startswith("gripper_collision: the cup")
    own = stage.refine(cand(busy, np.r_[labels[:-len(post)], np.ones(len(post), int)]), ctx)
    assert isinstance(own, Candidate)  # the part being picked goes up with the cup: never in the way
    assert stage.refine(Candidate.suction(site, None, "x"), ctx).extras == {}  # no scene: nothing to check


def test_a_learnt_outcome_scorer_puts_the_sites_it_expects_to_fail_last():
    from binpick.training.outcome_scorer import FEATURES, OutcomeScorer

    frame = _frame([(-0.1, 0.0, 0.08, 0.03), (0.1, 0.0, 0.08, 0.06)])
    # a scorer that has learnt that the high part fails: its chance falls with the part's height
    weights = tuple(-8.0 if f == "height_m" else 0.0 for f in FEATURES)
    scorer = OutcomeScorer(FEATURES, (0.0,) * 5 + (0.045,), (1.0,) * 5 + (0.015,), weights, 0.0, 40, 5, 1.0)
    ctx = StageContext(None, AvoidList(AvoidConfig()))
    cands = _stage(outcome_scorer=scorer).perceive([frame], ctx)
    assert cands[0].point_base_m[2] == pytest.approx(0.03, abs=0.004)  # the low part now comes first
    assert cands[-1].point_base_m[2] == pytest.approx(0.06, abs=0.004)
    assert all(0.0 <= c.extras["p_success"] <= 1.0 for c in cands)
    assert cands[-1].extras["p_success"] < 0.5 < cands[0].extras["p_success"]
    plain = _stage(outcome_scorer=scorer, demote_below=0.0).perceive([frame], ctx)
    assert plain[0].point_base_m[2] == pytest.approx(0.06, abs=0.004)  # nothing under 0: the seal's order
    with pytest.raises(ConfigError, match="demote_below"):
        _stage(demote_below=1.5)
