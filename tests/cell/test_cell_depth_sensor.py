"""A camera's depth sensor.

Its optional separate sensor (a Kinect's lower-resolution depth frame, seed 003 §III-C). Default: depth
registered to the colour pixels, as before (no meta key, same shape, config dict unchanged).
``depth_size_px`` set: an undistorted pinhole depth image of that size at the same pose, whose pixels a
colour pixel reaches through eq (1) of the two intrinsics.

Its failure model (:mod:`binpick.cell.sim.depth_sensor`, ``CameraConfig.depth_sensor``): projector
shadows beside near edges, steep and dark dropouts, speckle, flying pixels, disparity quantisation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from binpick.cell.interface import Frame, depth_intrinsics
from binpick.cell.sim.config import CameraConfig, DepthSensorModel, SimCellConfig
from binpick.cell.sim.depth_sensor import (
    dark_dropout_probability,
    flying_pixels,
    grey_intensity,
    incidence_rad,
    projector_shadow,
    quantise_disparity,
    simulate_depth,
    speckle_holes,
    steep_dropout_probability,
)
from binpick.cell.sim.lens import add_depth_noise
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
        if f.depth_m[v, u] == 0:
            continue  # a hole of the sensor model (a speckle blob)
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


# ----------------------------------------------------------------- the sensor's failure model

F_PX = 945.0
K_SMALL = CameraIntrinsics(200, 40, F_PX, F_PX, 99.5, 19.5)
OFF = DepthSensorModel(baseline_m=0.0, steep_angle_deg=90.0, steep_softness_deg=0.01, dark_dropout=0.0,
                       speckle_fraction=0.0, edge_dropout=0.0, flying_fraction=0.0, disparity_step_px=0.0)


def _step_scene(near_m: float = 0.9, far_m: float = 1.0) -> np.ndarray:
    """A floor at ``far_m`` with a box top at ``near_m`` over columns 100..149 (every row)."""
    d = np.full((40, 200), far_m, np.float32)
    d[:, 100:150] = near_m
    return d


@pytest.mark.parametrize("baseline_m", [0.075, -0.075])
def test_shadow_lies_beside_the_step_on_the_side_away_from_the_projector(baseline_m):
    d = _step_scene()
    width = F_PX * abs(baseline_m) * (1 / 0.9 - 1 / 1.0)  # the disparity difference: 7.9 px
    shadow = projector_shadow(d, F_PX, baseline_m)
    cols = np.nonzero(shadow[20])[0]
    assert (shadow == shadow[20]).all()  # every row the same scanline
    assert len(cols) == pytest.approx(width, abs=1.0)
    assert (np.diff(cols) == 1).all()  # one run, against the box
    if baseline_m > 0:  # projector to the right: the floor left of the box is in its shadow
        assert cols.max() == 99
    else:
        assert cols.min() == 150
    assert not shadow[:, 100:150].any()  # the box top itself is lit
    assert not projector_shadow(d, F_PX, 0.0).any()
    # through the whole model (everything else off): exactly those pixels become 0
    out = simulate_depth(d, K_SMALL, dataclasses.replace(OFF, baseline_m=baseline_m), 0.0, np.random.default_rng(0))
    np.testing.assert_array_equal(out == 0, shadow)


def test_a_thin_pole_shades_only_its_own_width():
    d = np.full((4, 200), 1.0, np.float32)
    d[:, 100:103] = 0.9  # 3 px wide, nearer than the 7.9 px disparity difference
    cols = np.nonzero(projector_shadow(d, F_PX, 0.075)[0])[0]
    assert len(cols) == pytest.approx(3, abs=1) and cols.max() < 100 - 4


def test_incidence_of_tilted_planes_and_steep_dropout():
    h, w = 41, 41
    K = CameraIntrinsics(w, h, F_PX, F_PX, 20.0, 20.0)
    u = np.arange(w, dtype=np.float64)[None, :].repeat(h, 0)
    for deg in (0.0, 30.0, 60.0, 85.0):
        # the plane through (0, 0, 1) whose normal is tilted by deg about y: z = 1 + tan·X, X = x·z
        x = (u - K.cx) / F_PX
        z = 1.0 / (1.0 - math.tan(math.radians(deg)) * x)
        inc = np.degrees(incidence_rad(z.astype(np.float32), K.fx, K.fy, K.cx, K.cy))
        assert inc[20, 20] == pytest.approx(deg, abs=0.2)
    p = steep_dropout_probability(np.radians(np.array([0.0, 75.0, 80.0, 85.0, 89.0, np.nan])), 80.0, 3.0)
    assert p[0] < 1e-9 and p[1] < 0.2 and p[2] == pytest.approx(0.5) and p[3] > 0.8 and p[4] > 0.95 and p[5] == 0
    # a grazing plane loses most of its pixels, a facing one keeps them all
    model = dataclasses.replace(OFF, steep_angle_deg=80.0, steep_softness_deg=3.0)
    Kp = CameraIntrinsics(w, h, F_PX, F_PX, 20.0, 20.0)
    x = (u - Kp.cx) / F_PX
    grazing = (1.0 / (1.0 - math.tan(math.radians(87.0)) * x)).astype(np.float32)[:, 5:35]
    facing = np.ones((h, 30), np.float32)
    Ks = CameraIntrinsics(30, h, F_PX, F_PX, 15.0, 20.0)
    assert (simulate_depth(grazing, Ks, model, 0.0, np.random.default_rng(1)) == 0).mean() > 0.8
    assert (simulate_depth(facing, Ks, model, 0.0, np.random.default_rng(1)) > 0).all()


def test_dark_surfaces_drop_out():
    assert dark_dropout_probability(np.array([0.0, 0.03, 0.06, 0.5]), 0.06, 0.8) == pytest.approx([0.8, 0.4, 0.0, 0.0])
    rgb = np.zeros((40, 200, 3), np.uint8)
    rgb[:, 100:] = 200  # the right half bright
    assert grey_intensity(rgb)[0, 150] == pytest.approx(200 / 255)
    model = dataclasses.replace(OFF, dark_intensity=0.06, dark_dropout=0.8)
    out = simulate_depth(np.ones((40, 200), np.float32), K_SMALL, model, 0.0, np.random.default_rng(2), rgb)
    assert (out[:, :100] == 0).mean() == pytest.approx(0.8, abs=0.05) and (out[:, 100:] > 0).all()
    with pytest.raises(ValueError, match="registered"):
        simulate_depth(np.ones((40, 200), np.float32), K_SMALL, model, 0.0, np.random.default_rng(2), rgb[:20])


def test_quantisation_steps_follow_the_disparity():
    fb = F_PX * 0.075
    z = np.linspace(0.5, 1.5, 20001, dtype=np.float32)[None, :]
    q = quantise_disparity(z, F_PX, 0.075, 0.125)
    disp = fb / q.astype(np.float64)
    np.testing.assert_allclose(disp / 0.125, np.round(disp / 0.125), atol=1e-3)  # multiples of the step
    for zc in (0.6, 1.0, 1.4):
        levels = np.unique(q[(z > zc - 0.02) & (z < zc + 0.02)])
        assert np.median(np.diff(levels)) == pytest.approx(zc**2 * 0.125 / fb, rel=0.05)  # Δz = z² q / (f b)
    assert np.abs(q - z).max() <= 1.5**2 * 0.125 / fb / 2 * 1.01
    assert quantise_disparity(np.zeros((2, 2), np.float32), F_PX, 0.075, 0.125).max() == 0
    np.testing.assert_array_equal(quantise_disparity(z, F_PX, 0.075, 0.0), z)


def test_flying_pixels_lie_between_the_two_sides():
    d = _step_scene()
    out = flying_pixels(d, 0.02, 1.0, np.random.default_rng(3))
    moved = out != d
    assert moved[:, [99, 100, 149, 150]].all() and moved.sum() == 4 * 40  # exactly the pixels on both edges
    assert ((out[moved] > 0.9 + 0.01) & (out[moved] < 1.0 - 0.01)).all()
    assert (flying_pixels(d, 0.02, 0.0, np.random.default_rng(3)) == d).all()


def test_speckle_covers_about_its_fraction():
    holes = speckle_holes((480, 640), 0.03, 2, np.random.default_rng(4))
    assert holes.mean() == pytest.approx(0.03, abs=0.006)


def test_model_is_deterministic_for_a_seed_and_off_is_the_noise_alone():
    rng = np.random.default_rng(9)
    d = _step_scene()
    rgb = (rng.random((40, 200, 3)) * 255).astype(np.uint8)  # some pixels dark
    m = DepthSensorModel()
    a = simulate_depth(d, K_SMALL, m, 0.0015, np.random.default_rng(5), rgb)
    b = simulate_depth(d, K_SMALL, m, 0.0015, np.random.default_rng(5), rgb)
    c = simulate_depth(d, K_SMALL, m, 0.0015, np.random.default_rng(6), rgb)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.dtype == np.float32 and 0 < (a == 0).mean() < 0.5
    off = dataclasses.replace(m, enabled=False)
    np.testing.assert_array_equal(simulate_depth(d, K_SMALL, off, 0.0015, np.random.default_rng(5), rgb),
                                  add_depth_noise(d, 0.0015, np.random.default_rng(5)))


def test_depth_sensor_config_overrides_validation_and_config_dict():
    cfg = apply_overrides(SimCellConfig(), ["cameras.overhead.depth_sensor.baseline_m=0.05",
                                            "cameras.overhead.depth_sensor.speckle_fraction=0"])
    m = cfg.camera("overhead").depth_sensor
    assert (m.baseline_m, m.speckle_fraction, m.enabled) == (0.05, 0.0, True)
    cams = {c["name"]: c for c in cfg.to_dict()["cameras"]}
    assert cams["overhead"]["depth_sensor"]["baseline_m"] == 0.05
    assert "depth_sensor" not in cams["wrist_left"]  # no depth: the model has no effect, keys as before
    off = apply_overrides(SimCellConfig(), ["cameras.overhead.depth_sensor.enabled=false"])
    assert "depth_sensor" not in off.to_dict()["cameras"][0]
    with pytest.raises(ConfigError, match="speckle_fraction"):
        DepthSensorModel(speckle_fraction=1.5)
    with pytest.raises(ConfigError, match="steep_angle_deg"):
        DepthSensorModel(steep_angle_deg=0.0)


def test_overhead_depth_has_the_sensor_holes_by_default():
    from binpick.cell.sim.cell import SimCell

    base = dataclasses.replace(SimCellConfig(), parts=("cuboid",), n_parts=4, seed=1)
    frames = {}
    for name, cfg in (("on", base), ("off", apply_overrides(base, ["cameras.overhead.depth_sensor.enabled=false"]))):
        cell = SimCell(cfg)
        try:
            frames[name] = cell.capture("overhead")
        finally:
            cell.rig.close()
    on, off = frames["on"].depth_m, frames["off"].depth_m
    assert (off > 0).all()  # the ideal render plus noise, as before
    assert 0.03 < (on == 0).mean() < 0.4
    both = (on > 0) & (off > 0)
    assert np.median(np.abs(on[both] - off[both])) < 0.004  # where measured, the same surfaces
