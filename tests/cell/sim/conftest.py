import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.geometry.transforms import R_TOOL_DOWN, make_T



@pytest.fixture(scope="module")
def box_cell() -> SimCell:
    """A small settled bin of convex parts, the robot at home."""
    return SimCell(SimCellConfig(parts=("cube", "cuboid", "octagonal_prism"), n_parts=8, seed=3))


def look_with(cell: SimCell, camera: str) -> None:
    """Put the robot where ``camera`` sees the bin: home for the overhead camera
    (the arm out of its view), else the tool 0.42 m over the bin looking down."""
    if camera == "overhead":
        cell.home()
    else:
        cell.move_tool(make_T(R_TOOL_DOWN, np.r_[cell.config.bin.center_xy_m, 0.42]), 0.8)
