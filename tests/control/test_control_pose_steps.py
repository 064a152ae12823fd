"""Seed 001's pure steps (Alg 1–5's geometry: occlusion pairs, merging, alignment, tracking, fusion, the
scan) and its settings."""

import dataclasses

import numpy as np
import pytest

from binpick.cell.interface import Frame
from binpick.cell.workspace import Box
from binpick.collect.pose_config import CAMERA
from binpick.control.pose_hierarchy import PoseHierarchyConfig
from binpick.control.pose_steps import (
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

INTR = CameraIntrinsics(640, 480, 514.68, 514.68, 319.5, 239.5, (0.0, 0.0, 0.0, 0.0, 0.0))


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
