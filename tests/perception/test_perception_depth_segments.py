"""Class-agnostic depth segments and suction seals on synthetic depth images (a camera 1 m above a floor,
looking straight down, boxes on the floor), at two image scales."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.geometry.camera import CameraIntrinsics
from binpick.perception.depth_segments import DepthSegmentConfig, covered_by, segment_depth
from binpick.perception.suction_seal import SealConfig, suction_sites


def _scene(scale: int = 1, boxes=((0.0, 0.0, 0.10, 0.08, 0.04),), holes: bool = False):
    """Depth of boxes ``(x, y, size_x, size_y, height)`` (metres) on a floor 1 m from the camera."""
    intr = CameraIntrinsics(160 * scale, 120 * scale, 150.0 * scale, 150.0 * scale, 80 * scale - 0.5,
                            60 * scale - 0.5)
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    rx, ry = (u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy
    depth = np.ones((intr.height, intr.width))
    for x, y, sx, sy, h in sorted(boxes, key=lambda b: b[4]):  # taller last: nearer wins
        z = 1.0 - h
        inside = (np.abs(rx * z - x) < sx / 2) & (np.abs(ry * z - y) < sy / 2)
        depth = np.where(inside, np.minimum(depth, z), depth)
    if holes:
        rng = np.random.default_rng(0)
        depth[rng.random(depth.shape) < 0.03] = 0.0
    return depth, intr


@pytest.mark.parametrize("scale", [1, 3])
def test_two_boxes_are_two_segments_at_any_scale(scale):
    depth, intr = _scene(scale, ((-0.12, 0.0, 0.10, 0.08, 0.04), (0.12, 0.02, 0.08, 0.08, 0.06)), holes=True)
    labels, segs, plane, xyz = segment_depth(depth, intr)
    assert len(segs) == 2
    assert plane is not None and plane.normal[2] < -0.99 and plane.d_m == pytest.approx(-1.0, abs=0.002)
    heights = sorted(s.height_m for s in segs)
    assert heights == pytest.approx([0.04, 0.06], abs=0.003)
    areas = sorted(s.area_m2 for s in segs)
    assert areas[0] == pytest.approx(0.0064, rel=0.3) and areas[1] == pytest.approx(0.008, rel=0.3)
    for s in segs:
        sites = suction_sites(xyz, labels, s.label, intr)
        assert sites and sites[0].score > 0.8
        u, v = (int(round(c)) for c in sites[0].uv_px)
        assert labels[v, u] == s.label and depth[v, u] > 0
        assert sites[0].normal_camera[2] < -0.99


def test_a_box_lying_on_another_is_seen_covering_it():
    depth, intr = _scene(2, ((0.0, 0.0, 0.16, 0.12, 0.03), (0.05, 0.0, 0.06, 0.05, 0.06)))
    labels, segs, _, xyz = segment_depth(depth, intr)
    assert len(segs) == 2
    low, high = sorted(segs, key=lambda s: s.height_m)
    cov = covered_by(labels, segs, xyz, band_px=5)
    assert cov[low.label] == [high.label] and cov[high.label] == []


def test_a_face_too_small_for_the_cup_has_no_site():
    depth, intr = _scene(2, ((0.0, 0.0, 0.02, 0.02, 0.04),))  # a 2 cm face, a 3 cm cup
    labels, segs, _, xyz = segment_depth(depth, intr, DepthSegmentConfig(min_area_m2=1e-4))
    assert len(segs) == 1
    assert suction_sites(xyz, labels, segs[0].label, intr, SealConfig(cup_radius_m=0.015)) == []
    assert suction_sites(xyz, labels, segs[0].label, intr, SealConfig(cup_radius_m=0.006))


def test_a_taller_neighbour_blocks_the_cup():
    # a low, wide box with a tall narrow post standing right beside its only sealing spot
    depth, intr = _scene(3, ((0.0, 0.0, 0.034, 0.034, 0.02), (0.03, 0.0, 0.02, 0.06, 0.10)))
    labels, segs, _, xyz = segment_depth(depth, intr)
    low = min(segs, key=lambda s: s.height_m)
    assert suction_sites(xyz, labels, low.label, intr, SealConfig(clearance_m=0.03)) == []
    assert suction_sites(xyz, labels, low.label, intr, SealConfig(clearance_height_m=0.2, clearance_m=0.03))


def test_the_empty_reference_is_the_support():
    depth, intr = _scene(1, ((0.0, 0.0, 0.10, 0.08, 0.04),))
    empty, _ = _scene(1, ())
    tilted = empty - 0.05 * np.linspace(-1, 1, empty.shape[1])[None]  # a floor no plane fit would reject
    depth = np.where(depth < 1.0, depth, tilted)
    labels, segs, _, _ = segment_depth(depth, intr, empty_m=tilted)
    assert len(segs) == 1 and segs[0].height_m > 0.02


def test_segments_carry_their_box_and_sites_in_it_are_the_same_as_over_the_whole_image():
    depth, intr = _scene(2, ((-0.12, 0.0, 0.10, 0.08, 0.04), (0.12, 0.02, 0.08, 0.08, 0.06)), holes=True)
    labels, segs, _, xyz = segment_depth(depth, intr)
    for s in segs:
        r0, r1, c0, c1 = s.box_px
        assert s.mask[r0:r1, c0:c1].sum() == s.mask.sum()  # the box holds the whole mask
        whole = suction_sites(xyz, labels, s.label, intr)
        boxed = suction_sites(xyz, labels, s.label, intr, box_px=s.box_px)
        assert [x.uv_px for x in boxed] == [x.uv_px for x in whole]
        assert [x.score for x in boxed] == pytest.approx([x.score for x in whole])


def test_a_known_support_plane_is_used_as_given():
    from binpick.perception.depth_segments import Plane

    depth, intr = _scene(1, ((0.0, 0.0, 0.10, 0.08, 0.04),))
    floor = Plane(np.array([0.0, 0.0, -1.0]), -1.0)
    _, segs, plane, _ = segment_depth(depth, intr, support=floor)
    assert plane is floor and len(segs) == 1 and segs[0].height_m == pytest.approx(0.04, abs=0.003)


def test_no_site_scores_at_or_below_the_minimum():
    depth, intr = _scene(1, ((0.0, 0.0, 0.10, 0.08, 0.04),), holes=True)
    labels, segs, _, xyz = segment_depth(depth, intr)
    scores = [s.score for s in suction_sites(xyz, labels, segs[0].label, intr, SealConfig(sites_per_segment=9))]
    assert len(scores) >= 2 and scores[-1] < scores[0]
    kept = suction_sites(xyz, labels, segs[0].label, intr, SealConfig(sites_per_segment=9, min_score=scores[-1]))
    assert [s.score for s in kept] == [s for s in scores if s > scores[-1]]
    with pytest.raises(Exception, match="min_score"):
        SealConfig(min_score=1.0)


def test_a_thin_plate_over_holes_in_the_empty_reference_is_one_whole_segment():
    from binpick.perception.depth_segments import completed_reference, fit_support_plane, plane_depth
    from binpick.geometry.depth import xyz_image

    depth, intr = _scene(2, ((0.0, 0.0, 0.12, 0.07, 0.004),))  # a 4 mm plate on the floor
    empty, _ = _scene(2, ())
    rng = np.random.default_rng(1)
    empty = np.where(rng.random(empty.shape) < 0.15, 0.0, empty)  # a dark floor: 15 % of it unmeasured
    cfg = DepthSegmentConfig(empty_tolerance_m=0.0016)
    plane = fit_support_plane(xyz_image(empty, intr), empty > 0, cfg)
    assert plane_depth(plane, intr) == pytest.approx(np.ones_like(empty), abs=1e-6)
    full = completed_reference(empty, intr, plane)
    assert np.all(full > 0) and np.array_equal(full[empty > 0], empty[empty > 0])
    _, holed, _, _ = segment_depth(depth, intr, cfg, empty_m=empty, support=plane)
    labels, segs, _, xyz = segment_depth(depth, intr, cfg, empty_m=full, support=plane)
    assert len(segs) == 1 and segs[0].area_m2 == pytest.approx(0.12 * 0.07, rel=0.15)
    assert sum(s.area_m2 for s in holed) < 0.9 * segs[0].area_m2  # the holes cut it before
    assert suction_sites(xyz, labels, segs[0].label, intr, SealConfig(min_score=0.7))
    assert completed_reference(empty, intr, None) is not None


def test_a_centre_scale_ranks_the_sites_near_the_part_s_centre_first():
    # a long bar with noisy depth: every site on its top seals about as well, so the seal alone picks one
    # anywhere along it; weighed by the distance from the centroid, the first site is near the middle
    depth, intr = _scene(3, ((0.02, 0.0, 0.16, 0.04, 0.03),))
    depth = depth + np.random.default_rng(1).normal(0.0, 0.0004, depth.shape)
    labels, segs, _, xyz = segment_depth(depth, intr)
    bar = max(segs, key=lambda s: s.height_m)
    seal = SealConfig(sites_per_segment=3, max_ring_rms_m=0.003)
    plain = suction_sites(xyz, labels, bar.label, intr, seal)
    centred = suction_sites(xyz, labels, bar.label, intr, SealConfig(**{**seal.__dict__, "centre_scale_m": 0.02}))
    assert [s.rank for s in plain] == [s.score for s in plain]  # no centre scale: the score ranks
    assert abs(centred[0].point_camera_m[0] - 0.02) < 0.01 and centred[0].centre_m < 0.01
    assert max(s.centre_m for s in plain) > 0.03  # the plain ranking keeps sites far along the bar
    ranks = [s.rank for s in centred]
    assert ranks == sorted(ranks, reverse=True) and all(s.rank <= s.score for s in centred)
    with pytest.raises(Exception, match="centre_scale_m"):
        SealConfig(centre_scale_m=0.0)
