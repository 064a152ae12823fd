"""The first level's fine step: part silhouettes on overhead windows, by size and colour, nearest the CFN."""

import cv2
import numpy as np
import pytest

from binpick.cell.interface import Frame
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import invert_T, make_T, transform_points
from binpick.perception.overhead_refine import (
    RefineConfig,
    crop_window,
    part_candidates,
    refine_on_overhead,
    tile_centres,
)
from binpick.perception.part_look import LookConfig, PartLook, chromaticity, looks_like_part, shape_references

INTR = CameraIntrinsics.from_fovy(640, 480, np.radians(28.5))
T_BASE_CAM = make_T(np.diag([1.0, -1.0, -1.0]), np.array([0.45, 0.0, 1.01]))  # straight down, as the cell's
PLANE_Z = 0.045
BIN_LO, BIN_HI = np.array([0.20, -0.20]), np.array([0.70, 0.20])
BLUE, RED = (40, 90, 180), (180, 60, 40)
LOOK = PartLook(areas_m2=(0.06 * 0.04,), chromas=(chromaticity(np.array([BLUE])),))


def _draw(rgb, centre_xy, size_m, yaw, colour):
    c, s = np.cos(yaw), np.sin(yaw)
    half = np.array(size_m) / 2
    corners = [np.r_[np.asarray(centre_xy) + np.array([[c, -s], [s, c]]) @ (half * sg), PLANE_Z]
               for sg in ([-1, -1], [1, -1], [1, 1], [-1, 1])]
    uv = project_points(transform_points(invert_T(T_BASE_CAM), np.array(corners)), INTR)
    cv2.fillPoly(rgb, [np.round(uv * 16).astype(np.int32)], colour, lineType=cv2.LINE_AA, shift=4)


def _frame(*parts):
    rgb = np.full((480, 640, 3), (10, 15, 40), np.uint8)  # the dark blue bin floor
    for p in parts:
        _draw(rgb, *p)
    return Frame("overhead", rgb, None, INTR, T_BASE_CAM, 0.0)


def _segment(rgb):  # anything bright and saturated: parts of every colour (the colour check must sort them)
    return (rgb.max(axis=2).astype(np.float32) > 100).astype(np.float32)


def test_tiles_cover_the_bin_and_overlap():
    fp = (0.30, 0.225)
    centres = np.array(tile_centres(BIN_LO, BIN_HI, fp, 0.10))
    xs, ys = np.unique(centres[:, 0]), np.unique(centres[:, 1])
    assert xs.min() - fp[0] / 2 <= BIN_LO[0] + 1e-9 and xs.max() + fp[0] / 2 >= BIN_HI[0] - 1e-9
    assert ys.min() - fp[1] / 2 <= BIN_LO[1] + 1e-9 and ys.max() + fp[1] / 2 >= BIN_HI[1] - 1e-9
    assert np.all(fp[0] - np.diff(xs) >= 0.10 - 1e-9) and np.all(fp[1] - np.diff(ys) >= 0.10 - 1e-9)
    assert len(tile_centres(BIN_LO, BIN_LO + 0.1, fp, 0.10)) == 1  # a region smaller than one window


def test_crop_window_spans_the_footprint_at_the_points_depth():
    u0, v0, w, h = crop_window(_frame(), np.array([0.45, 0.0, PLANE_Z]), (0.30, 0.225))
    depth = 1.01 - PLANE_Z
    assert w == pytest.approx(0.30 * INTR.fx / depth, abs=1) and h == pytest.approx(0.225 * INTR.fy / depth, abs=1)
    assert u0 + w / 2 == pytest.approx(INTR.cx, abs=1) and v0 + h / 2 == pytest.approx(INTR.cy, abs=1)


@pytest.mark.parametrize("xy, yaw", [((0.45, 0.0), 0.3), ((0.33, 0.11), 1.2), ((0.60, -0.07), 2.5)])
def test_the_part_is_found_to_a_fraction_of_a_millimetre(xy, yaw):
    found = part_candidates(_frame((xy, (0.06, 0.04), yaw, BLUE)), _segment, PLANE_Z, BIN_LO, BIN_HI, LOOK)
    assert len(found) == 1  # seen whole in several overlapping windows, kept once
    np.testing.assert_allclose(found[0].point_base_m, [*xy, PLANE_Z], atol=5e-4)
    assert found[0].area_m2 == pytest.approx(0.0024, rel=0.1)


def _stain(rgb, centre_xy, radius_m, colour):
    uv = project_points(transform_points(invert_T(T_BASE_CAM), np.array([[*centre_xy, PLANE_Z]])), INTR)[0]
    cv2.circle(rgb, tuple(int(round(x)) for x in uv), int(round(radius_m * INTR.fx / (1.01 - PLANE_Z))), colour, -1)


def test_a_part_on_a_stain_of_another_colour_is_cut_from_it():
    flat = _frame(((0.45, 0.0), (0.06, 0.04), 0.0, BLUE))
    look = PartLook(LOOK.areas_m2, LOOK.chromas, shape_references([_segment(flat.rgb) > 0.5]))
    frame = _frame()
    _stain(frame.rgb, (0.35, 0.045), 0.03, RED)  # the network (here: anything bright) merges the two
    _draw(frame.rgb, (0.38, 0.06), (0.06, 0.04), 0.4, BLUE)
    found = part_candidates(frame, _segment, PLANE_Z, BIN_LO, BIN_HI, look)
    assert len(found) == 1
    np.testing.assert_allclose(found[0].point_base_m[:2], [0.38, 0.06], atol=1e-3)
    same_colour = _frame()
    _stain(same_colour.rgb, (0.36, 0.05), 0.028, BLUE)  # the part's colour and size, but round
    assert part_candidates(same_colour, _segment, PLANE_Z, BIN_LO, BIN_HI, look) == []


def test_other_colours_and_sizes_are_passed_over():
    frame = _frame(((0.30, 0.10), (0.06, 0.04), 0.0, RED), ((0.60, 0.10), (0.12, 0.08), 0.0, BLUE),
                   ((0.45, -0.10), (0.06, 0.04), 0.5, BLUE))
    found = part_candidates(frame, _segment, PLANE_Z, BIN_LO, BIN_HI, LOOK)
    assert [np.round(c.point_base_m[:2], 3).tolist() for c in found] == [[0.45, -0.1]]
    loose = LookConfig(max_chroma_dist=1.0, area_ratio=(0.1, 10.0))
    assert len(part_candidates(frame, _segment, PLANE_Z, BIN_LO, BIN_HI, LOOK, RefineConfig(), loose)) == 3


def test_refine_takes_the_part_nearest_the_cfn_answer():
    frame = _frame(((0.30, 0.10), (0.06, 0.04), 0.0, BLUE), ((0.60, -0.10), (0.06, 0.04), 0.7, BLUE))
    near_second = np.array([0.52, -0.02, PLANE_Z])  # between the parts, nearer the second
    best = refine_on_overhead(frame, near_second, _segment, PLANE_Z, BIN_LO, BIN_HI, LOOK)
    np.testing.assert_allclose(best.point_base_m[:2], [0.60, -0.10], atol=5e-4)
    capped = RefineConfig(max_shift_m=0.05)
    assert refine_on_overhead(frame, near_second, _segment, PLANE_Z, BIN_LO, BIN_HI, LOOK, capped) is None
    assert refine_on_overhead(_frame(), near_second, _segment, PLANE_Z, BIN_LO, BIN_HI, LOOK) is None


def test_looks_like_part_checks_size_and_colour():
    blue = np.array([BLUE] * 10)
    assert looks_like_part(blue, 0.0024, LOOK)
    assert looks_like_part(blue // 5, 0.0024, LOOK)  # the same part in weak light
    assert not looks_like_part(np.array([RED] * 10), 0.0024, LOOK)
    assert not looks_like_part(blue, 0.0024 * 2, LOOK) and not looks_like_part(blue, 0.0024 * 0.4, LOOK)


def test_chromaticity_ignores_brightness():
    assert chromaticity(np.array([[40, 90, 180]])) == pytest.approx(chromaticity(np.array([[8, 18, 36]])))
    assert chromaticity(np.array([[0, 0, 0]])) == pytest.approx((1 / 3, 1 / 3))
