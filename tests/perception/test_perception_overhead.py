"""First level: (m, n) → pixel → bin plane, and masking of failed spots."""

import numpy as np
import pytest

from binpick.cell.interface import Frame
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import invert_T, make_T, transform_points
from binpick.perception.networks import mn_to_pixel
from binpick.perception.overhead_locate import Suppressed, locate_on_plane, suppress_regions
from binpick.synth.grid import pixels_to_mn

INTR = CameraIntrinsics.from_fovy(640, 480, np.radians(30.0), dist=(-0.08, 0.03, 0.0, 0.0, 0.0))
T_BASE_CAM = make_T(np.diag([1.0, -1.0, -1.0]), np.array([0.45, 0.0, 1.0]))  # looking straight down


def _frame(rgb=None):
    rgb = np.zeros((480, 640, 3), np.uint8) if rgb is None else rgb
    return Frame("overhead", rgb, None, INTR, T_BASE_CAM, 1.5)


def test_mn_to_pixel_inverts_the_synthesis_label():
    u, v = 123.25, 400.5
    np.testing.assert_allclose(mn_to_pixel(pixels_to_mn(u, v, 640, 480), 640, 480), [u, v])


@pytest.mark.parametrize("point", [[0.45, 0.0, 0.03], [0.30, 0.12, 0.03], [0.62, -0.15, 0.03]])
def test_a_located_pixel_lands_on_the_plane_point(point):
    P = np.array(point)
    uv = project_points(transform_points(invert_T(T_BASE_CAM), P[None]), INTR)[0]
    mn = pixels_to_mn(uv[0], uv[1], 640, 480)
    fix = locate_on_plane(_frame(), lambda rgb: mn, plane_z_m=0.03)
    np.testing.assert_allclose(fix.point_base_m, P, atol=1e-6)
    assert fix.stamp_s == 1.5


def test_suppressed_discs_show_the_background():
    frame = _frame(np.full((480, 640, 3), 200, np.uint8))
    background = np.zeros((480, 640, 3), np.uint8)
    centre = np.array([0.45, 0.0, 0.03])
    out = suppress_regions(frame, [Suppressed(centre, 0.03)], background)
    uv = project_points(transform_points(invert_T(T_BASE_CAM), centre[None]), INTR)[0].round().astype(int)
    assert out[uv[1], uv[0]].tolist() == [0, 0, 0]
    assert out[5, 5].tolist() == [200, 200, 200]
    r_px = 0.03 * INTR.fx / 0.97
    assert (out[..., 0] == 0).sum() == pytest.approx(np.pi * r_px**2, rel=0.1)
