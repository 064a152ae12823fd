"""A camera's optional separate depth sensor (a Kinect's lower-resolution depth frame, seed 003 §III-C).

Default: depth registered to the colour pixels, as before (no meta key, same shape, config dict unchanged).
``depth_size_px`` set: an undistorted pinhole depth image of that size at the same pose, whose pixels a
colour pixel reaches through eq (1) of the two intrinsics.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from binpick.cell.interface import Frame, depth_intrinsics
from binpick.cell.sim.config import CameraConfig, SimCellConfig
from binpick.config_override import apply_overrides
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.color_depth_map import color_depth_map_from_intrinsics
from binpick.geometry.transforms import invert_T, transform_points

pytest.importorskip("mujoco")

SENSOR = ["cameras.overhead.depth_size_px=[320,240]"]


def test_config_fields_validate_and_override():
    cfg = apply_overrides(SimCellConfig(), ["cameras.overhead.depth_size_px=[512,424]",
                                            "cameras.overhead.depth_fovy_deg=60"])
    cam = cfg.camera("overhead")
    assert cam.depth_size_px == (512, 424) and cam.depth_fovy_deg == 60.0
    assert cfg.to_dict()["cameras"][0]["depth_size_px"] == (512, 424)
    with pytest.raises(ConfigError, match="has_depth"):
        CameraConfig("wrist_left", depth_size_px=(320, 240))
    with pytest.raises(ConfigError, match="depth_size_px too"):
        CameraConfig("overhead", has_depth=True, depth_fovy_deg=40.0)
    with pytest.raises(ConfigError, match="16..2048"):
        CameraConfig("overhead", has_depth=True, depth_size_px=(8, 240))
    # unset, the fields stay out of the config dict (cache keys made from it stay what they were)
    fields = {f.name for f in dataclasses.fields(CameraConfig)}
    assert set(SimCellConfig().to_dict()["cameras"][0]) == fields - {"depth_size_px", "depth_fovy_deg"}


def test_depth_intrinsics_helper_falls_back_to_the_colour_intrinsics():
    K = CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
    Kd = CameraIntrinsics(32, 24, 25.0, 25.0, 15.5, 11.5)
    f = Frame("overhead", np.zeros((48, 64, 3), np.uint8), np.ones((48, 64), np.float32), K, np.eye(4), 0.0)
    assert depth_intrinsics(f) is K
    assert depth_intrinsics(dataclasses.replace(f, meta={"depth_intrinsics": Kd})) is Kd


def test_default_depth_is_registered_to_the_colour_pixels():
    from binpick.cell.sim.cell import SimCell

    cell = SimCell(dataclasses.replace(SimCellConfig(), n_parts=2, seed=3))
    try:
        f = cell.capture("overhead")
        assert f.depth_m.shape == f.rgb.shape[:2] == (480, 640)
        assert "depth_intrinsics" not in f.meta and depth_intrinsics(f) is f.intrinsics
        assert cell.setups["overhead"].depth_intrinsics is None
        # the capture's depth path is the registered render, untouched
        np.testing.assert_array_equal(cell.rig.sensor_depth_m(cell.data, "overhead"),
                                      cell.rig.depth_m(cell.data, "overhead"))
        canvases = [s.canvas for s in cell.setups.values()]
        assert cell.model.vis.global_.offwidth == max(c.width for c in canvases)
        assert cell.model.vis.global_.offheight == max(c.height for c in canvases)
    finally:
        cell.rig.close()


def test_separate_depth_sensor_reads_a_top_face_centre_where_eq1_maps_its_colour_pixel():
    from binpick.cell.sim.cell import SimCell

    cell = SimCell(apply_overrides(dataclasses.replace(SimCellConfig(), n_parts=4, seed=2), SENSOR))
    try:
        f = cell.capture("overhead")
        truth = cell.render_truth("overhead")  # noise-free, lined up with the colour image
        tops = {}
        for s in cell.part_states():
            pts = cell.part_surface_points(s.id)
            tops[s.id] = pts[pts[:, 2] > pts[:, 2].max() - 0.001].mean(axis=0)  # top face (within 1 mm)
    finally:
        cell.rig.close()
    assert f.rgb.shape == (480, 640, 3) and f.depth_m.shape == (240, 320)
    Kd = depth_intrinsics(f)
    assert Kd == f.meta["depth_intrinsics"] == CameraIntrinsics.from_fovy(320, 240, math.radians(28.5))
    assert not Kd.has_distortion
    cmap = color_depth_map_from_intrinsics(f.intrinsics.without_distortion(), Kd)
    assert (cmap.l_x, cmap.l_y) == pytest.approx((0.5, 0.5))  # depth pixels twice the colour pixels' size

    checked = 0
    for pid, top in tops.items():
        P_cam = transform_points(invert_T(f.T_base_camera), top[None])
        uv_c = project_points(P_cam, f.intrinsics)[0]  # the (distorted) colour pixel
        iv, iu = round(uv_c[1]), round(uv_c[0])
        if truth["instances"][iv, iu] != pid or abs(truth["depth_m"][iv, iu] - P_cam[0, 2]) > 0.001:
            continue  # hidden by another part, or over a hole of this one (a part upside down)
        uv_d = cmap.apply(project_points(P_cam, f.intrinsics, distort=False))[0]  # eq (1) of the undistorted pixel
        np.testing.assert_allclose(uv_d, project_points(P_cam, Kd)[0], atol=1e-9)
        u, v = np.floor(uv_d + 0.5).astype(int)
        # depth noise σ = 1.5 mm at 1 m; a flat top face: the reading is the point's depth
        assert f.depth_m[v, u] == pytest.approx(P_cam[0, 2], abs=0.005)
        checked += 1
    assert checked >= 2


def test_depth_sensor_larger_than_the_colour_canvas_gets_its_offscreen_buffer():
    from binpick.cell.sim.cell import SimCell

    cell = SimCell(apply_overrides(dataclasses.replace(SimCellConfig(), n_parts=0, seed=0),
                                   ["cameras.overhead.depth_size_px=[720,560]", "cameras.overhead.depth_fovy_deg=40"]))
    try:
        f = cell.capture("overhead")
        assert cell.model.vis.global_.offwidth >= 720 and cell.model.vis.global_.offheight >= 560
    finally:
        cell.rig.close()
    assert f.depth_m.shape == (560, 720)
    # the empty bin's floor (1.0 m under the camera) fills the middle of the wider depth view
    assert np.median(f.depth_m[230:330, 310:410]) == pytest.approx(1.0, abs=0.003)
