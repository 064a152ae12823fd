"""Seed 003 §III-C in the cell through a Cell and a Stager: the plate's views recover the true colour → depth map."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from binpick.cell.interface import Frame, depth_intrinsics
from binpick.cell.sim.config import SimCellConfig
from binpick.collect.color_depth_views import calibrate_color_depth, rectangle_views
from binpick.config_override import apply_overrides
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.color_depth_map import color_depth_map_from_intrinsics
from binpick.wiring.sim import sim_workcell

GRID = np.column_stack([g.ravel() for g in np.meshgrid(np.linspace(0, 639, 17), np.linspace(0, 479, 13))])


@pytest.fixture(scope="module")
def workcell():
    """A cell whose overhead camera has a 320 x 240 depth sensor (true map: l = 0.5, b = -0.25), 6 parts in its bin."""
    return sim_workcell(apply_overrides(dataclasses.replace(SimCellConfig(), n_parts=6),
                                        ["cameras.overhead.depth_size_px=[320,240]"]))


def test_calibration_over_the_emptied_bin_recovers_the_true_map(workcell):
    cal = calibrate_color_depth(workcell.cell, workcell.stager, "overhead", n_measurements=6, tilt_deg=1.5)
    assert not workcell.stager.part_ids()  # the stager emptied the bin first
    f = workcell.cell.capture("overhead")
    truth = color_depth_map_from_intrinsics(f.intrinsics.without_distortion(), depth_intrinsics(f))
    m = cal.cmap
    assert len(cal.uv_color_px) == 24 and cal.side_scales.shape == (6, 2) and cal.depth_size_px == (320, 240)
    # through the cell's depth sensor model (dropouts and flying pixels along the plate's outline): a fifth
    # of a per cent in scale, under half a depth pixel over the image (ideal depth: 1e-4 and 0.05 px)
    err = float(np.abs(m.apply(GRID) - truth.apply(GRID)).max())
    print(f"{m}: map error {err:.3f} depth px, residual rms {cal.residual_rms_px:.3f} px")
    assert abs(m.l_x - truth.l_x) < 2e-3 and abs(m.l_y - truth.l_y) < 2e-3
    assert err < 0.5 and cal.residual_rms_px < 0.4
    # a larger outline is planned farther away (it must fit in both images): the size is the given one
    near = rectangle_views(workcell.cell, workcell.stager, n_measurements=2, seed=3)
    far = rectangle_views(workcell.cell, workcell.stager, n_measurements=2, seed=3,
                          size_m=tuple(np.asarray(workcell.stager.board_size_m) * 1.2))
    assert len(far.views) == 2 and far.depth_intrinsics.width == 320
    assert min(v.distance_m for v in far.views) > 1.1 * min(v.distance_m for v in near.views)


def test_a_camera_without_a_separate_depth_sensor_is_refused():
    K = CameraIntrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)

    class Registered:  # depth registered to the colour pixels
        def capture(self, camera):
            return Frame(camera, np.zeros((48, 64, 3), np.uint8), np.ones((48, 64), np.float32), K, np.eye(4), 0.0)

    class Holder:
        light_presets = ("strong",)
        board_size_m = (0.31, 0.235)

        def new_bin(self, seed, n_parts=None, light=None):
            pass

        def show_board(self, T):
            pass

    with pytest.raises(ConfigError, match="depth_size_px"):
        calibrate_color_depth(Registered(), Holder())
    with pytest.raises(ConfigError, match="n_measurements"):
        calibrate_color_depth(Registered(), Holder(), n_measurements=1)
    with pytest.raises(ConfigError, match="light"):
        calibrate_color_depth(Registered(), Holder(), light="dim")
