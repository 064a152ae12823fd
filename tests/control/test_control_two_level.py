"""The two-level controller in the cell: the retract-and-retry path and a full cycle.

The networks are replaced by scripted first-level answers and the cell's own
instance masks, so that these tests check the control logic alone.
"""

import dataclasses

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.control.two_level import TwoLevelConfig, TwoLevelController
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.synth.grid import pixels_to_mn

CUBOID_TOP_Z_M = 0.045  # the bin floor (1 cm) plus the cuboid's 35 mm, lying flat


class _TruthSegmenter:
    """The part mask of the camera whose frame was last captured with exactly this image."""

    def __init__(self, cell: SimCell) -> None:
        self.cell, self.frames = cell, {}
        capture = cell.capture

        def spy(camera):
            f = capture(camera)
            self.frames[id(f.rgb)] = camera
            return f

        cell.capture = spy

    def __call__(self, rgb):
        return (self.cell.render_truth(self.frames[id(rgb)])["instances"] > 0).astype(np.float32)


def _mn_of(cell: SimCell, point_world: np.ndarray) -> tuple[float, float]:
    f = cell.capture("overhead")
    uv = project_points(transform_points(invert_T(f.T_base_camera), point_world[None]), f.intrinsics)[0]
    return pixels_to_mn(uv[0], uv[1], f.intrinsics.width, f.intrinsics.height)


@pytest.fixture(scope="module")
def cell():
    c = SimCell(SimCellConfig(parts=("cuboid",), n_parts=1, seed=3))
    c.place_part(1, (0.62, 0.12))
    c.wait(0.5)
    return c


def test_part_not_in_view_retracts_and_restarts_the_first_level(cell):
    part_xy = cell.part_states()[0].T_world_part[:2, 3]
    wrong = _mn_of(cell, np.array([0.27, -0.16, 0.02]))  # an empty corner of the bin
    right = _mn_of(cell, np.r_[part_xy, 0.02])
    calls = []

    def locate(rgb):  # answers the empty corner until the controller has restarted once
        calls.append(rgb)
        return right if len(calls) > 5 else wrong

    ctl = TwoLevelController(cell, locate, _TruthSegmenter(cell), TwoLevelConfig(plane_z_m=CUBOID_TOP_Z_M),
                             overhead_background=np.zeros((480, 640, 3), np.uint8))
    result = ctl.cycle()
    assert result.relocations == 1
    assert result.success, result.reason
    assert 1 <= result.iterations <= 8
    assert cell.part_states()[0].status == "in_tray"
    # The failed spot was masked for the next first-level images.
    assert ctl._suppressed and np.linalg.norm(ctl._suppressed[0][0].center_base_m[:2] - [0.27, -0.16]) < 0.02


def test_nothing_found_anywhere_gives_up_after_the_relocation_limit():
    cell = SimCell(SimCellConfig(parts=("cuboid",), n_parts=0, seed=0))
    empty = _mn_of(cell, np.array([0.45, 0.0, 0.02]))
    cfg = TwoLevelConfig(max_relocations=1, plane_z_m=CUBOID_TOP_Z_M)
    result = TwoLevelController(cell, lambda rgb: empty, _TruthSegmenter(cell), cfg).cycle()
    assert not result.attempted and not result.success
    assert result.relocations == 2 and result.reason.startswith("not_in_view")


def _tilted(est):
    """``est`` with its normal leaned 20° about base x (what a bad pair view gives)."""
    a = np.radians(20.0)
    return dataclasses.replace(est, normal_base=np.array([0.0, -np.sin(a), np.cos(a)]))


def _plane_too_high(est):
    """``est`` on a plane 20 mm above where its centroids meet (a face the dense disparity matched wrongly)."""
    return dataclasses.replace(est, point_base_m=est.point_base_m + [0.0, 0.0, 0.02])


@pytest.mark.parametrize("second_look_m, bad_view",
                         [(0.04, _tilted), (0.0, _tilted), (0.04, _plane_too_high), (0.0, _plane_too_high)])
def test_a_doubtful_estimate_is_looked_at_again_from_shifted_views(second_look_m, bad_view):
    cell = SimCell(SimCellConfig(parts=("cuboid",), n_parts=1, seed=3))
    cell.place_part(1, (0.55, -0.05))
    cell.wait(0.5)
    part_mn = _mn_of(cell, np.r_[cell.part_states()[0].T_world_part[:2, 3], 0.02])
    cfg = TwoLevelConfig(plane_z_m=CUBOID_TOP_Z_M, max_relocations=0, second_look_m=second_look_m)
    ctl = TwoLevelController(cell, lambda rgb: part_mn, _TruthSegmenter(cell), cfg)
    stereo, views = ctl._stereo, []

    def centred_views_lean(expected_base_m=None):  # only the view from straight above the part is bad
        views.append(expected_base_m)
        est = stereo(expected_base_m)
        return bad_view(est) if est is not None and expected_base_m is None else est

    ctl._stereo = centred_views_lean
    result = ctl.cycle()
    if second_look_m:
        assert result.success, result.reason
        assert any(v is not None for v in views)  # looked again, at the estimate
        assert result.iterations >= 2  # the servo's view and at least one shifted one
    elif bad_view is _plane_too_high:  # no other view: the first estimate, pickable, stands
        assert result.success, result.reason
        assert all(v is None for v in views)
    else:
        assert not result.attempted and result.reason.startswith("not_in_view")
        assert all(v is None for v in views)
