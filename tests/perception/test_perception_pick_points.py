"""Pick points from the class map and depth: faces split at creases, base-frame points, pick order."""

import numpy as np
import pytest

from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import make_T
from binpick.perception.bin_roi import Roi
from binpick.perception.pick_points import PickPointConfig, pick_targets
from binpick.perception.watershed_instances import WatershedConfig

INTR = CameraIntrinsics(160, 120, 200.0, 200.0, 79.5, 59.5)
# camera 1 m above the base origin looking straight down: x_cam = x_base, y_cam = -y_base, z_cam = -z_base
T_BASE_CAMERA = make_T(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 1.0]))


def _scene():
    """A floor at z = 0 and one part (class 1) whose top has a flat face (left, 30 mm high) and a face
    sloping down at 40° to the right; depth is planar (camera z)."""
    u, v = np.meshgrid(np.arange(160), np.arange(120))
    x = (u - 79.5) / 200.0  # metres at 1 m; the slope changes z a little, ignored by this small-angle scene
    height = np.zeros((120, 160))
    part = (u >= 40) & (u < 120) & (v >= 30) & (v < 90)
    flat = part & (u < 90)
    slope = part & (u >= 90)
    height[flat] = 0.03
    height[slope] = 0.03 - np.tan(np.radians(40)) * (x[slope] - x[0, 90])
    depth = (1.0 - height).astype(np.float32)
    classes = np.zeros((120, 160), np.uint8)
    classes[part] = 1
    inner = part & (u >= 44) & (u < 116) & (v >= 34) & (v < 86)
    classes[part & ~inner] = 2  # border band
    return classes, depth, flat


def test_the_face_rule_picks_the_middle_of_the_flat_face():
    classes, depth, flat = _scene()
    labels, targets = pick_targets(classes, depth, INTR, T_BASE_CAMERA, Roi(0, 0, 160, 120), 1, WatershedConfig(),
                                   PickPointConfig(rule="face", smooth_px=0.0))
    assert len(targets) == 1
    t = targets[0]
    v, u = np.nonzero(flat)
    assert abs(t.centre_px[0] - u.mean()) < 2.5 and abs(t.centre_px[1] - v.mean()) < 1.0
    np.testing.assert_allclose(t.normal_base, [0.0, 0.0, 1.0], atol=0.02)
    assert t.point_base_m[2] == pytest.approx(0.03, abs=1e-4)
    # the paper's centre is the middle of the whole instance, on the crease side of the flat face
    _, centre = pick_targets(classes, depth, INTR, T_BASE_CAMERA, Roi(0, 0, 160, 120), 1, WatershedConfig(),
                             PickPointConfig(rule="centre", smooth_px=0.0))
    assert centre[0].centre_px[0] > t.centre_px[0] + 10


def test_targets_come_highest_first_and_in_the_base_frame():
    classes, depth, _ = _scene()
    classes[:, :30] = 0
    classes[5:25, 2:22] = 1  # a second, lower part at the left edge region
    classes[5:25, 2:22][[0, -1]] = 2
    depth[5:25, 2:22] = 0.99  # 10 mm high
    _, targets = pick_targets(classes, depth, INTR, T_BASE_CAMERA, Roi(0, 0, 160, 120), 1, WatershedConfig(),
                              PickPointConfig(smooth_px=0.0))
    assert [round(float(t.point_base_m[2]), 3) for t in targets] == [0.03, 0.01]
    low = targets[1]
    # pixel (u, v) → base (x, y) = ((u − cx)·z/f, −(v − cy)·z/f) for this camera
    z = 0.99
    px = z / 200  # the point is the median of the whole pixels around the pick pixel: within half a pixel
    assert low.point_base_m[0] == pytest.approx((low.centre_px[0] - 79.5) * px, abs=0.6 * px)
    assert low.point_base_m[1] == pytest.approx(-(low.centre_px[1] - 59.5) * px, abs=0.6 * px)
