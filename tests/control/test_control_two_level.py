"""The two-level controller in the cell: the retract-and-retry path and a full cycle.

The networks are replaced by scripted first-level answers and the cell's own
instance masks, so that these tests check the control logic alone.
"""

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
