"""Seed 003 §III-C in the cell: eq (1) measured with a rectangle recovers the sensor's true map.

The cell's overhead camera (640 x 480 colour, lens distortion) gets a 320 x 240 depth sensor of the same
field of view, so its true map is ``l = 0.5``, ``b = -0.25`` (``color_depth_map_from_intrinsics`` of the
undistorted colour model and the depth model). Tolerances: a depth pixel is twice a colour pixel, and the
depth step at the plate's outline is binary (no anti-aliasing), so a side parallel to the pixel rows (the
paper's condition) is located only to ±0.5 depth px (σ ≈ 0.3 px per corner coordinate); 40 corners average
that to a map good to about 0.2 depth px (a fifth of a depth pixel, half a colour pixel) over the image.
A plate turned 1.5° crosses many pixel rows per side and is located to a few hundredths. The depth
sensor's faults (holes and flying pixels at the plate's outline) are off here: this measures eq (1)'s
geometry, not the sensor.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from binpick.calibration.color_depth import FLIP
from binpick.cell.sim.stager import SimStager
from binpick.collect.color_depth_views import calibrate_color_depth
from binpick.calibration.color_depth_rectangle import find_rectangle_color, find_rectangle_depth
from binpick.calibration.color_depth_storage import (
    ColorDepthCalibration,
    load_color_depth_calibration,
    save_color_depth_calibration,
)
from binpick.cell.interface import Frame, depth_intrinsics
from binpick.errors import CalibrationError, StepHint
from binpick.geometry.camera import (
    CameraIntrinsics,
    backproject,
    pixels_to_rays,
    project_points,
    undistort_pixels,
)
from binpick.geometry.color_depth_map import (
    color_depth_map_from_intrinsics,
    depth_at_color_pixels,
)
from binpick.geometry.transforms import rotation_about_axis, transform_points

pytest.importorskip("mujoco")

GRID = np.column_stack([g.ravel() for g in np.meshgrid(np.linspace(0, 639, 17), np.linspace(0, 479, 13))])


@pytest.fixture(scope="module")
def cell():
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.config_override import apply_overrides

    c = SimCell(apply_overrides(dataclasses.replace(SimCellConfig(), n_parts=0, seed=0),
                                ["cameras.overhead.depth_size_px=[320,240]",
                                 "cameras.overhead.depth_sensor.enabled=false"]))
    yield c
    c.rig.close()


@pytest.fixture(scope="module")
def truth(cell):
    f = cell.capture("overhead")
    return color_depth_map_from_intrinsics(f.intrinsics.without_distortion(), depth_intrinsics(f))


def _map_error(cal, truth) -> float:
    return float(np.abs(cal.cmap.apply(GRID) - truth.apply(GRID)).max())


@pytest.mark.parametrize("tilt_deg, map_tol, rms_tol", [(0.0, 0.3, 0.5), (1.5, 0.08, 0.2)])
def test_calibration_recovers_the_true_map(cell, truth, tilt_deg, map_tol, rms_tol):
    assert (truth.l_x, truth.l_y, truth.b_x, truth.b_y) == pytest.approx((0.5, 0.5, -0.25, -0.25))
    cal = calibrate_color_depth(cell, SimStager(cell), "overhead", n_measurements=10, tilt_deg=tilt_deg)
    m = cal.cmap
    print(f"tilt {tilt_deg}°: {m} residual rms {cal.residual_rms_px:.3f} max {cal.residual_max_px:.3f} depth px, "
          f"map error {_map_error(cal, truth):.3f} depth px; paper's side ratios {cal.side_scales.mean(0)} "
          f"± {cal.side_scales.std(0)}")
    assert len(cal.uv_color_px) == 40 and cal.side_scales.shape == (10, 2)
    assert abs(m.l_x - truth.l_x) < 1e-3 and abs(m.l_y - truth.l_y) < 1e-3  # 0.2 %
    assert abs(m.b_x - truth.b_x) < 0.5 and abs(m.b_y - truth.b_y) < 0.5  # depth px
    assert _map_error(cal, truth) < map_tol
    assert cal.residual_rms_px < rms_tol
    assert np.abs(cal.side_scales - 0.5).max() < 5e-3  # each of the paper's ten length ratios: a depth px per side


@pytest.mark.parametrize("tilt_deg", [0.0, 1.5])
def test_corners_found_in_both_images_match_the_plate(cell, tilt_deg):
    from binpick.cell.sim.board import BoardSpec

    f0 = cell.capture("overhead")
    T_cam = f0.T_base_camera
    turn = rotation_about_axis(np.array([0.0, 0.0, 1.0]), np.radians(tilt_deg))
    p_cam = np.array([0.04, -0.025, 0.62])
    T_board = np.eye(4)
    T_board[:3, :3], T_board[:3, 3] = T_cam[:3, :3] @ turn @ FLIP, T_cam[:3, :3] @ p_cam + T_cam[:3, 3]
    cell.show_board(T_board)
    try:
        f = cell.capture("overhead")
    finally:
        cell.show_board(None)
    spec = BoardSpec()
    hw, hh = spec.size_m[0] / 2 + spec.margin_m, spec.size_m[1] / 2 + spec.margin_m
    # the backing plate's front face (1.1 mm behind the printed face), corners TL, TR, BR, BL in the image
    outline = np.array([[-hw, hh, -0.0011], [hw, hh, -0.0011], [hw, -hh, -0.0011], [-hw, -hh, -0.0011]])
    P_cam = transform_points(np.linalg.inv(T_cam) @ T_board, outline)
    want_c = project_points(P_cam, f.intrinsics, distort=False)
    want_d = project_points(P_cam, depth_intrinsics(f))
    got_c = find_rectangle_color(f.rgb, f.intrinsics)
    got_d = find_rectangle_depth(f.depth_m, 0.57, 0.65)
    err_c, err_d = np.abs(got_c - want_c).max(), np.abs(got_d - want_d).max()
    print(f"tilt {tilt_deg}°: corner error colour {err_c:.3f} px, depth {err_d:.3f} px")
    assert err_c < 0.3  # anti-aliased colour edges, undistorted
    assert err_d < (0.6 if tilt_deg == 0 else 0.2)  # a binary depth step: ±0.5 px unless the side is slanted


def test_backprojecting_colour_pixels_through_the_map_gives_the_3d_point(cell):
    """Eq (1) → depth z, then eq (2)–(3) along the colour pixel's ray: points on the plate and on the floor."""
    cal = calibrate_color_depth(cell, SimStager(cell), "overhead", n_measurements=10, seed=1)
    f0 = cell.capture("overhead")
    T_cam = f0.T_base_camera
    plate_d = 0.7
    T_board = np.eye(4)
    T_board[:3, :3], T_board[:3, 3] = T_cam[:3, :3] @ FLIP, T_cam[:3, :3] @ np.array([-0.03, 0.02, plate_d]) + T_cam[:3, 3]
    cell.show_board(T_board)
    try:
        f = cell.capture("overhead")
    finally:
        cell.show_board(None)
    # colour pixels (of the delivered, distorted image): on the plate's white margin, and on the bin floor
    margin = np.array([[-0.14, 0.1, -0.0011], [0.14, -0.1, -0.0011]])  # the backing's face, 1.1 mm behind the print
    uv_plate = project_points(transform_points(np.linalg.inv(T_cam) @ T_board, margin), f.intrinsics)
    uv_floor = np.array([[530.0, 250.0], [300.0, 80.0]])  # the empty bin's floor beside the plate
    uv = np.vstack([uv_plate, uv_floor])
    z = depth_at_color_pixels(f.depth_m, undistort_pixels(uv, cal.color_intrinsics), cal.cmap)  # eq (1)
    P = transform_points(T_cam, backproject(uv, z, f.intrinsics))  # eq (2)-(3), undistorting the pixel
    # truth: where each pixel's ray meets the backing's face, or the bin floor (z = 0.01 m)
    rays = transform_points(T_cam, pixels_to_rays(uv, f.intrinsics)) - T_cam[:3, 3]
    n, p0 = T_board[:3, 2], transform_points(T_board, np.array([[0.0, 0.0, -0.0011]]))[0]
    t_plate = (n @ (p0 - T_cam[:3, 3])) / (rays[:2] @ n)
    t_floor = (0.01 - T_cam[2, 3]) / rays[2:, 2]
    want = T_cam[:3, 3] + np.concatenate([t_plate, t_floor])[:, None] * rays
    err_mm = 1e3 * np.linalg.norm(P - want, axis=1)
    print(f"back-projection error {np.round(err_mm, 2)} mm")
    assert err_mm.max() < 5.0  # depth noise σ = 1.5 mm at 1 m


def test_save_load_and_the_missing_calibration_error(tmp_path):
    from binpick.geometry.color_depth_map import ColorDepthMap

    K = CameraIntrinsics(640, 480, 945.0, 945.0, 319.5, 239.5, (-0.08, 0.03, 0.0, 0.0, 0.0))
    uv = np.array([[10.0, 20.0], [600.0, 400.0]])
    cal = ColorDepthCalibration("overhead", ColorDepthMap(0.5, 0.5, -0.25, -0.25), K, (320, 240), "paper", 0.4, 0.7,
                                uv, uv / 2, np.array([[0.5, 0.5]]))
    path = save_color_depth_calibration(tmp_path / "cd" / "overhead.json", cal)
    back = load_color_depth_calibration(path)
    assert back.cmap == cal.cmap and back.color_intrinsics == K and back.depth_size_px == (320, 240)
    np.testing.assert_array_equal(back.uv_color_px, uv)
    np.testing.assert_allclose(back.depth_pixels(uv), cal.depth_pixels(uv))
    with pytest.raises(CalibrationError, match=r"nope\.json; calibrate the colour-depth map of camera 'overhead'") as e:
        load_color_depth_calibration(tmp_path / "nope.json")
    assert e.value.hint == StepHint("calibrate_color_depth", (("camera", "overhead"),
                                                              ("out", str(tmp_path / "nope.json"))))
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(CalibrationError, match="not a colour-depth calibration"):
        load_color_depth_calibration(tmp_path / "bad.json")
    frame = Frame("overhead", np.zeros((480, 640, 3), np.uint8), np.zeros((424, 512), np.float32), K, np.eye(4), 0.0)
    with pytest.raises(CalibrationError, match="calibrate the colour-depth map of camera 'overhead' again"):
        back.check_frame(frame)
    back.check_frame(dataclasses.replace(frame, depth_m=np.zeros((240, 320), np.float32)))
