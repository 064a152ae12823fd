"""The second level on a synthetic parallel pair: the part's point, and the silhouettes it passes over."""

import dataclasses

import cv2
import numpy as np
import pytest

from binpick.cell.interface import Frame
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import invert_T, make_T, transform_points
from binpick.perception.overhead_locate import Suppressed
from binpick.perception.part_look import PartLook, chromaticity
from binpick.perception.stereo_part import StereoConfig, locate_in_pair

INTR = CameraIntrinsics.from_fovy(640, 480, np.radians(45.0))
DOWN = np.diag([1.0, -1.0, -1.0])
TOOL = np.array([0.45, 0.0, 0.045 + 0.49])  # the pair 0.49 m above the parts' tops
T_LEFT, T_RIGHT = make_T(DOWN, TOOL - [0.075, 0, 0]), make_T(DOWN, TOOL + [0.075, 0, 0])
TOP_Z = 0.045
BLUE, RED = (40, 90, 180), (180, 60, 40)
LOOK = PartLook((0.06 * 0.04,), (chromaticity(np.array([BLUE])),))
CFG = StereoConfig(surface=False)


def _image(T_base_cam, parts):
    rgb = np.full((480, 640, 3), (10, 15, 40), np.uint8)
    for xy, colour in parts:
        corners = np.array([[xy[0] + dx, xy[1] + dy, TOP_Z] for dx, dy in
                            ((-0.03, -0.02), (0.03, -0.02), (0.03, 0.02), (-0.03, 0.02))])
        uv = project_points(transform_points(invert_T(T_base_cam), corners), INTR)
        cv2.fillPoly(rgb, [np.round(uv * 16).astype(np.int32)], colour, lineType=cv2.LINE_AA, shift=4)
    return rgb


def _pair(left_parts, right_parts=None):
    left = Frame("wrist_left", _image(T_LEFT, left_parts), None, INTR, T_LEFT, 0.0)
    right = Frame("wrist_right", _image(T_RIGHT, left_parts if right_parts is None else right_parts), None, INTR,
                  T_RIGHT, 0.0)
    return left, right


def _prob(frame):
    return (frame.rgb.max(axis=2) > 100).astype(np.float32)


def _locate(left, right, **kw):
    return locate_in_pair(left, right, _prob(left), _prob(right), np.r_[TOOL[:2], TOP_Z], CFG, **kw)


def test_the_part_under_the_pair_is_triangulated():
    left, right = _pair([((0.46, 0.01), BLUE)])
    est = _locate(left, right, look=LOOK)
    assert est.equation == "eq24"
    np.testing.assert_allclose(est.point_base_m, [0.46, 0.01, TOP_Z], atol=1.5e-3)
    # without a plane fit the point is the centroids' own
    np.testing.assert_array_equal(est.centroid_point_base_m, est.point_base_m)
    assert est.plane_offset_m == 0.0
    lifted = dataclasses.replace(est, point_base_m=est.point_base_m + [0.0, 0.0, 0.012])
    assert lifted.plane_offset_m == pytest.approx(0.012)
    assert dataclasses.replace(est, centroid_point_base_m=None).plane_offset_m == 0.0


def test_an_interferent_nearer_the_axis_is_passed_over():
    left, right = _pair([((0.45, 0.0), RED), ((0.52, 0.06), BLUE)])
    assert _locate(left, right).point_base_m[:2] == pytest.approx([0.45, 0.0], abs=2e-3)  # no look: nearest
    np.testing.assert_allclose(_locate(left, right, look=LOOK).point_base_m[:2], [0.52, 0.06], atol=2e-3)


def test_a_spot_where_a_pick_failed_is_passed_over():
    left, right = _pair([((0.45, 0.0), BLUE), ((0.38, -0.07), BLUE)])
    est = _locate(left, right, look=LOOK, avoid=[Suppressed(np.array([0.45, 0.0, TOP_Z]), 0.035)])
    np.testing.assert_allclose(est.point_base_m[:2], [0.38, -0.07], atol=2e-3)


def test_a_pairing_at_an_impossible_depth_is_refused():
    # the right image shows the part far off to the side: pairing it would put the part 25 cm over the bin floor
    left, right = _pair([((0.45, 0.0), BLUE)], [((0.30, 0.0), BLUE)])
    assert _locate(left, right, look=LOOK) is None
    loose = locate_in_pair(left, right, _prob(left), _prob(right), np.r_[TOOL[:2], TOP_Z],
                           StereoConfig(surface=False, depth_tol_m=2.0), LOOK)
    assert loose is not None and loose.point_base_m[2] > 0.2
