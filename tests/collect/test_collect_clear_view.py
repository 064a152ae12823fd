"""Whether the arm at a pose hides the bin from the overhead camera, measured with the camera (real cell)."""

import pytest

pytest.importorskip("mujoco")

from binpick.cell.sim.cell import SimCell  # noqa: E402
from binpick.cell.sim.config import SimCellConfig  # noqa: E402
from binpick.collect.clear_view import clear_of_view  # noqa: E402


def test_the_tray_is_out_of_view_and_over_the_bin_is_not():
    cell = SimCell(SimCellConfig(parts=("cuboid",), n_parts=0, seed=0))
    tray = clear_of_view(cell, "overhead", (0.05, 0.50, 0.25))
    assert tray.clear and tray.pose_share <= 1.5 * tray.noise_share + 0.005
    over = clear_of_view(cell, "overhead", (0.45, 0.0, 0.30))
    assert not over.clear and over.pose_share > 0.01
    unreachable = clear_of_view(cell, "overhead", (3.0, 0.0, 0.30))
    assert not unreachable.clear
