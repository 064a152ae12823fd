"""Seed 001's controller (Alg 1–5) in the cell, with perception replaced by the cell's ground truth.

Detections are the true instance masks' boxes, poses the true top-face centres and normals, and the
occlusion answers the cell's own occlusion relations (the bench's ``TruthPerception``), so that these
tests check the control logic alone: picks, the 3 × 10 loop limits and the unreachable path,
upside-down parts, the occlusion filter.
"""

import dataclasses

import numpy as np
import pytest

from binpick.bench.pose_hierarchy_bench import TruthPerception
from binpick.cell.interface import Frame
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import FaultConfig, SimCellConfig
from binpick.cell.sim.staging import pose_part
from binpick.cell.workspace import Box
from binpick.control.pose_hierarchy import (
    PoseHierarchyConfig,
    PoseHierarchyController,
    Selection,
    alignment_error,
    alignment_pose,
    fuse_estimates,
    is_upside_down,
    merge_views,
    scan_views,
    select_highest,
    track_detection,
    unoccluded,
)
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import rotation_about_axis
from binpick.perception.pose_estimate import PoseEstimate
from binpick.synth.pose_captures import CAMERA, DEFAULT_PART, resting_pose

INTR = CameraIntrinsics(640, 480, 514.68, 514.68, 319.5, 239.5, (0.0, 0.0, 0.0, 0.0, 0.0))


def _flat_cell(xys, seed: int = 3, faults: FaultConfig | None = None, flipped: tuple[int, ...] = ()) -> SimCell:
    """Octagonal prisms lying flat (or upside down) at ``xys``, settled."""
    cell = SimCell(SimCellConfig(parts=(DEFAULT_PART,), n_parts=len(xys), seed=seed, faults=faults or FaultConfig()))
    for pid, xy in enumerate(xys, start=1):
        R = rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.pi) if pid in flipped else np.eye(3)
        geo = cell.part_types[cell.part_kind[pid]]
        pose_part(cell, pid, resting_pose(geo.visual_vertices, R, xy, cell.config.bin.floor_thickness_m))
    cell.wait(0.4)
    return cell


def _controller(cell: SimCell, eyes: TruthPerception, **kw) -> PoseHierarchyController:
    estimate, occlusion = kw.pop("estimate", eyes.estimate), kw.pop("occlusion", eyes.occlusion)
    cfg = dataclasses.replace(PoseHierarchyConfig(), **kw)
    return PoseHierarchyController(cell, eyes.detect, estimate, occlusion, cfg)


def _status(cell: SimCell) -> dict[int, str]:
    return {p.id: p.status for p in cell.part_states()}


# ----------------------------------------------------------------------------- in the cell


def test_truth_perception_picks_every_part():
    cell = _flat_cell([(0.40, -0.06), (0.53, 0.07)])
    results = _controller(cell, TruthPerception(cell)).select_and_pick(max_attempts=4)
    picked = [r for r in results if r.success]
    assert len(picked) == 2, [r.reason for r in results]
    assert set(_status(cell).values()) == {"in_tray"}
    for r in picked:  # exact poses: aligned at the second look (the first one is from 0.6 m above)
        assert r.pick_attempts == 1 and len(r.aligning_iterations) == 1 and 1 <= r.aligning_iterations[0] <= 3
    assert not results[-1].found  # Alg 1 ends when FindObject finds nothing


def test_estimates_that_never_converge_stop_after_3_attempts_of_10_iterations():
    cell = _flat_cell([(0.45, 0.0)])
    eyes = TruthPerception(cell)
    calls = []

    def wobbly(frame, boxes):  # the true origin, the normal tilted ±12° in turn: never settles
        calls.append(1)
        R = rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.radians(12.0 if len(calls) % 2 else -12.0))
        out = []
        for e in eyes.estimate(frame, boxes):
            out.append(dataclasses.replace(e, normal_base=R @ e.normal_base))
        return out

    suction = []
    set_suction = cell.set_suction
    cell.set_suction = lambda on: (suction.append(on), set_suction(on))[1]
    r = _controller(cell, eyes, estimate=wobbly).cycle()
    assert r.found and r.attempted and not r.success
    assert r.reason.startswith("unreachable"), r.reason
    assert r.aligning_iterations == (10, 10, 10) and r.pick_attempts == 0
    assert True not in suction  # no grasp was tried
    assert _status(cell) == {1: "in_bin"}


def test_failed_grasps_are_retried_up_to_three_times():
    cell = _flat_cell([(0.45, 0.02)], faults=FaultConfig(suction_failure_rate=1.0))
    ctl = _controller(cell, TruthPerception(cell))
    selection = ctl.find_object()
    assert selection is not None
    r = ctl.try_to_pick(selection)
    assert r.attempted and not r.success and r.reason == "no_seal"
    assert r.pick_attempts == 3 and len(r.aligning_iterations) == 3 and max(r.aligning_iterations) <= 10
    assert _status(cell) == {1: "in_bin"}


def test_upside_down_part_is_reported_and_left():
    cell = _flat_cell([(0.45, 0.0)], flipped=(1,))
    results = _controller(cell, TruthPerception(cell)).select_and_pick(max_attempts=3)
    assert results[0].found and not results[0].attempted and results[0].reason.startswith("upside_down")
    assert "remove it by hand" in results[0].reason
    assert len(results) == 2 and not results[1].found  # not selected again: the loop ends
    assert _status(cell) == {1: "in_bin"}


def test_occlusion_answer_drops_the_detection_underneath():
    cell = _flat_cell([(0.40, 0.0), (0.49, 0.0)])  # close: centre distance < 1.4 mean box width
    eyes = TruthPerception(cell)
    asked = []

    def b_on_a(frame, a, b):
        asked.append((eyes.part_of(frame, a), eyes.part_of(frame, b)))
        return "right"

    sel = _controller(cell, eyes, occlusion=b_on_a).find_object()
    assert asked == [(1, 2)]
    assert sel is not None and sel.occluded == 1 and sel.detections == 2
    assert np.linalg.norm(sel.estimate.p_base_m[:2] - [0.49, 0.0]) < 0.01  # part 2: part 1 was dropped


# ----------------------------------------------------------------------------- pure steps


def _est(p, n=(0.0, 0.0, 1.0)) -> PoseEstimate:
    n = np.asarray(n, float) / np.linalg.norm(n)
    return PoseEstimate(np.array([0.0, 0.0, 64.0, 64.0]), np.zeros(3), n, np.asarray(p, float), n, np.asarray(p, float))


def test_unoccluded_follows_the_pair_answers():
    boxes = np.array([[100, 100, 80, 80], [170, 100, 80, 80], [400, 300, 80, 80], [470, 300, 80, 80]], float)
    answers = {(100.0, 170.0): "right", (400.0, 470.0): "left"}
    frame = Frame(CAMERA, np.zeros((480, 640, 3), np.uint8), None, INTR, np.eye(4), 0.0)
    keep = unoccluded(frame, boxes, lambda f, a, b: answers[(a[0], b[0])])
    assert keep.tolist() == [False, True, True, False]
    with pytest.raises(ValueError, match="left, right or same"):
        unoccluded(frame, boxes, lambda f, a, b: "up")


def test_merge_select_and_upside_down():
    a, b, c = _est((0.4, 0.0, 0.05)), _est((0.41, 0.0, 0.06)), _est((0.6, 0.1, 0.09))
    assert merge_views([([a], []), ([b, c], [])], 0.04) == [a, c]  # b is a seen again
    assert merge_views([([a], []), ([c], [b])], 0.04) == [c]  # occluded in the other view
    assert select_highest([a, c]) is c and select_highest([]) is None
    assert is_upside_down(_est((0, 0, 0), (0.1, 0.0, -1.0))) and not is_upside_down(_est((0, 0, 0), (0.5, 0, 0.8)))


def test_alignment_pose_is_aligned_and_errors_measure_the_offset():
    e = _est((0.45, 0.02, 0.05), (0.3, -0.2, 0.9))
    T = alignment_pose(e, 0.3, x_hint=np.array([1.0, 0.0, 0.0]))
    assert alignment_error(T, e, 0.3) == pytest.approx((0.0, 0.0), abs=1e-9)
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    moved = T.copy()
    moved[:3, 3] += 0.004 * T[:3, 0]
    assert alignment_error(moved, e, 0.3)[0] == pytest.approx(0.004)
    tilted = T.copy()
    tilted[:3, :3] = T[:3, :3] @ rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.radians(6.0))
    assert alignment_error(tilted, e, 0.3)[1] == pytest.approx(6.0)


def _boxed(box, p=(0.0, 0.0, 0.4)) -> PoseEstimate:
    return dataclasses.replace(_est(p), box=np.asarray(box, float))


def test_tracking_picks_the_box_at_the_previous_estimates_pixel():
    T = np.eye(4)  # camera at the base origin looking along base z
    frame = Frame(CAMERA, np.zeros((480, 640, 3), np.uint8), None, INTR, T, 0.0)
    previous = _est((0.0, 0.0, 0.4))  # projects to the principal point (319.5, 239.5)
    near = _boxed((300, 220, 60, 60))  # centre (330, 250): 15 px away
    far = _boxed((100, 100, 60, 60))
    assert track_detection(frame, [far, None, near], previous, 0.5) == 2
    assert track_detection(frame, [far], previous, 0.5) is None
    assert track_detection(frame, [_boxed((330, 250, 20, 20))], previous, 0.5) is None  # 20 px, box 20: too far
    assert track_detection(frame, [], previous, 0.5) is None


def test_fusion_weights_near_views_and_renormalises():
    T = np.eye(4)
    a = _est((0.0, 0.0, 0.6), (0.2, 0.0, 1.0))
    b = _est((0.03, 0.0, 0.3), (-0.2, 0.0, 1.0))
    f = fuse_estimates([a, b], T)
    w = np.array([1 / 0.36, 1 / 0.09])
    assert f.p_base_m[0] == pytest.approx(0.03 * w[1] / w.sum())
    assert np.linalg.norm(f.normal_base) == pytest.approx(1.0)
    assert f.normal_base[0] < 0  # the nearer view weighs 4 ×
    np.testing.assert_allclose(f.p_camera_m, f.p_base_m)  # camera = base here
    assert f.box is b.box and fuse_estimates([a], T) is a
    with pytest.raises(ValueError):
        fuse_estimates([], T)


def test_scan_takes_two_views_only_when_one_does_not_cover_the_bin():
    box = Box((0.218, -0.182, 0.005), (0.682, 0.182, 0.18))
    one = scan_views(box, INTR, 0.6, 8)
    assert len(one) == 1 and one[0][:3, 3] == pytest.approx([0.45, 0.0, 0.605])
    two = scan_views(box, INTR, 0.3, 8)
    assert len(two) == 2 and [T[0, 3] for T in two] == pytest.approx([0.334, 0.566])
    assert all(T[2, 2] == -1.0 for T in two)  # looking straight down


def test_config_rejects_bad_limits():
    from binpick.errors import ConfigError

    with pytest.raises(ConfigError, match="max_align_iterations"):
        PoseHierarchyConfig(max_align_iterations=0)
    with pytest.raises(ConfigError, match="min_above_m"):
        PoseHierarchyConfig(min_above_m=0.7)
    sel = Selection(_est((0, 0, 0)), 1, 1, 0)
    assert sel.views == 1
