"""Wrist-camera views of a part: pure geometry, the staged camera, the view check, and the 8-fold
augmentation's rotation rule re-rendered in the cell."""

import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.pose_config import CAMERA
from binpick.collect.pose_staging import resting_pose
from binpick.collect.pose_views import (
    camera_pose_for_pixel,
    check_view,
    jitter_box,
    mask_box,
    pose_camera,
    tool_camera,
    view_rotation,
)
from binpick.errors import ConfigError
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import invert_T, rotation_about_axis, transform_points
from binpick.perception.pose_estimate import crop_box_patch, square_box
from binpick.perception.pose_labels import part_normal_in_camera, position_coefficients
from binpick.perception.pose_symmetries import (
    SYMMETRIES,
    PatchSymmetry,
    apply_to_patch,
    symmetry_matrix,
    transform_normal,
    transform_position,
)
from binpick.wiring.sim import pose_cell_config, sim_workcell


@pytest.fixture(scope="module")
def staged():
    """One octagonal prism leaning 20° at the bin centre."""
    wc = sim_workcell(pose_cell_config(SimCellConfig(), n_parts=1))
    wc.stager.new_bin(0, 1)
    verts = wc.labels.part_vertices(1)
    b = wc.cell.describe().bin
    T_part = resting_pose(verts, rotation_about_axis(np.array([0.6, 0.8, 0.0]), np.radians(20))
                          @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), 0.3), b.center_xy_m, b.floor_z_m)
    wc.stager.place_part(1, T_part)
    return wc, verts, T_part


def test_pure_geometry():
    mask = np.zeros((10, 12), bool)
    mask[2:5, 3:9] = True
    np.testing.assert_array_equal(mask_box(mask), [3, 2, 6, 3])
    assert mask_box(np.zeros((4, 4), bool)) is None
    box = jitter_box(np.array([10.0, 20.0, 30.0, 30.0]), np.random.default_rng(0), 0.2, 0.1)
    assert box[2] == box[3] and 30 / 1.2 <= box[2] <= 30 * 1.2
    R = view_rotation(np.array([0.0, 0.0, 1.0]), np.radians(30), 0.5, 0.2)
    assert np.degrees(np.arccos(-R[2, 2])) == pytest.approx(30)  # the optical axis 30° off straight down
    from binpick.geometry.camera import CameraIntrinsics

    K = CameraIntrinsics(640, 480, 500.0, 500.0, 319.5, 239.5, (-0.1, 0.03, 0.0, 0.0, 0.0))
    T = camera_pose_for_pixel(R, np.array([0.4, 0.1, 0.05]), np.array([100.0, 400.0]), 0.5, K)
    p = transform_points(invert_T(T), np.array([[0.4, 0.1, 0.05]]))
    assert p[0, 2] == pytest.approx(0.5)
    np.testing.assert_allclose(project_points(p, K)[0], [100.0, 400.0], atol=1e-6)


def test_the_camera_goes_where_asked_and_the_view_check_sees_the_part(staged):
    wc, verts, T_part = staged
    intr, T_tc = tool_camera(wc.cell, CAMERA)
    top = T_part[:3, :3] @ [0, 0, 0.02] + T_part[:3, 3]
    T_cam = camera_pose_for_pixel(view_rotation(T_part[:3, 2], 0.3, 1.0, 0.4), top,
                                  np.array([intr.cx, intr.cy]), 0.5, intr)
    assert pose_camera(wc.stager, T_cam, T_tc)
    np.testing.assert_allclose(wc.cell.capture(CAMERA).T_base_camera, T_cam, atol=2e-3)
    view = check_view(wc.cell, wc.stager, wc.labels, CAMERA, 1, verts, T_part, T_tc, 0.98, 4)
    assert view is not None and view.visible_px > 1000
    x, y, w, h = view.mask_box
    assert x < intr.cx < x + w and y < intr.cy < y + h
    # the part at the image's border: not wholly in view
    T_away = camera_pose_for_pixel(view_rotation(T_part[:3, 2], 0.3, 1.0, 0.4), top, np.array([620.0, intr.cy]), 0.5,
                                   intr)
    assert pose_camera(wc.stager, T_away, T_tc)
    assert check_view(wc.cell, wc.stager, wc.labels, CAMERA, 1, verts, T_part, T_tc, 0.98, 4) is None
    with pytest.raises(ConfigError, match="fixed"):
        tool_camera(wc.cell, "overhead")


def test_rolling_the_camera_re_renders_the_rotated_patch_and_label(staged):
    """The 8-fold augmentation's rotation rule against the simulator: roll the camera 90° about its optical
    axis (the part's top centre on the principal point), re-render, and compare with the transformed sample."""
    wc, _, T_part = staged
    intr, T_tc = tool_camera(wc.cell, CAMERA)
    top = T_part[:3, :3] @ [0, 0, 0.02] + T_part[:3, 3]
    R0 = view_rotation(T_part[:3, 2], np.radians(25), 1.0, 0.4)

    def shoot(roll_rad, box=None):
        R = R0 @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), roll_rad)
        T_cam = camera_pose_for_pixel(R, top, np.array([intr.cx, intr.cy]), 0.55, intr)  # below the cup in view
        assert pose_camera(wc.stager, T_cam, T_tc)
        frame = wc.cell.capture(CAMERA)
        if box is None:
            box = square_box(mask_box(wc.labels.render_truth(CAMERA)["instances"] == 1))
        patch, box = crop_box_patch(frame.rgb, box, 64)
        p = invert_T(frame.T_base_camera) @ np.r_[top, 1.0]
        return patch, part_normal_in_camera(frame.T_base_camera, T_part), position_coefficients(p[:3], intr, box), box

    patch0, n0, c0, box0 = shoot(0.0)
    centre0 = box0[:2] - 0.5 + box0[2:] / 2 - [intr.cx, intr.cy]
    for quarter in (1, 2, 3):
        g = PatchSymmetry(quarter, False)
        centre = symmetry_matrix(g) @ centre0 + [intr.cx, intr.cy]
        patch, n, c, _ = shoot(quarter * np.pi / 2, np.r_[centre + 0.5 - box0[2:] / 2, box0[2:]])
        diffs = {h: np.abs(apply_to_patch(h, patch0).astype(int) - patch).mean() for h in SYMMETRIES}
        assert min(diffs, key=diffs.get) == g and diffs[g] < 3.0, diffs
        assert sorted(diffs.values())[1] > 3 * diffs[g]
        np.testing.assert_allclose(transform_normal(g, n0), n, atol=1e-4)
        np.testing.assert_allclose(transform_position(g, c0, box0[2]), c, atol=0.05)
