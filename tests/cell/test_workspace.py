import numpy as np
import pytest

from binpick.cell.sim.config import BinConfig
from binpick.cell.sim.config import ToolGeometry
from binpick.cell.sim.workspace_layout import cell_workspace
from binpick.cell.workspace import Box, WorkspaceLimits


def test_box_contains_and_grows():
    b = Box((0, 0, 0), (1, 1, 1))
    assert b.contains(np.array([[0.5, 0.5, 0.5], [1.2, 0.5, 0.5]])).tolist() == [True, False]
    assert b.grown(0.3).contains(np.array([1.2, 0.5, 0.5]))[0]


def test_low_positions_only_inside_the_low_zones():
    ws = WorkspaceLimits(Box((-1, -1, 0), (1, 1, 1)), 0.2, (("bin", Box((0, 0, 0), (0.5, 0.5, 0.2))),))
    assert ws.violation(np.array([[0.2, 0.2, 0.05], [0.9, 0.9, 0.5]])) is None
    assert "safe height" in ws.violation(np.array([[0.7, 0.2, 0.05]]))
    assert "reach box" in ws.violation(np.array([[2.0, 0.0, 0.5]]))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        ws.violation(np.zeros((3, 2)))


def test_cell_workspace_keeps_the_cup_off_the_bin_walls():
    b, tool = BinConfig(), ToolGeometry()
    ws = cell_workspace(b, tool)
    wall_y = b.center_xy_m[1] + b.inner_size_m[1] / 2
    x = b.center_xy_m[0]
    assert ws.allowed(np.array([[x, wall_y - tool.cup_radius_m - 0.01, 0.05]]))[0]
    assert not ws.allowed(np.array([[x, wall_y - tool.cup_radius_m + 0.002, 0.05]]))[0]
    assert not ws.allowed(np.array([[x, wall_y + 0.006, b.wall_height_m]]))[0]  # on the wall's top
    assert ws.allowed(np.array([[x, wall_y, b.wall_height_m + 0.05]]))[0]  # well above it
    assert ws.tolerant(0.003).allowed(np.array([[x, wall_y - tool.cup_radius_m - 0.001, 0.05]]))[0]


def test_tightened_limits_keep_a_margin_inside_every_face():
    ws = WorkspaceLimits(Box((-1, -1, 0), (1, 1, 1)), 0.2, (("bin", Box((0, 0, 0), (0.5, 0.5, 0.2))),))
    inner = ws.tightened(0.015)
    assert ws.allowed(np.array([[0.7, 0.0, 0.21]]))[0] and not inner.allowed(np.array([[0.7, 0.0, 0.21]]))[0]
    assert ws.allowed(np.array([[0.49, 0.2, 0.1]]))[0] and not inner.allowed(np.array([[0.49, 0.2, 0.1]]))[0]
    assert inner.allowed(np.array([[0.25, 0.25, 0.1], [0.7, 0.0, 0.25]])).all()


def test_a_tool_a_hair_outside_may_lift_out_but_not_one_further_out():
    ws = WorkspaceLimits(Box((-1, -1, 0), (1, 1, 1)), 0.2, (("bin", Box((0, 0, 0), (0.5, 0.5, 0.2))),))
    lift = np.array([[0.502, 0.25, 0.1], [0.502, 0.25, 0.3]])  # a guarded stop halted it 2 mm past the zone
    assert ws.violation(lift) is not None and ws.path_violation(lift) is None
    far = np.array([[0.51, 0.25, 0.1], [0.51, 0.25, 0.3]])
    assert ws.path_violation(far) is not None
    inside_then_out = np.array([[0.25, 0.25, 0.1], [0.502, 0.25, 0.1]])
    assert ws.path_violation(inside_then_out) is not None  # from inside, the strict limits hold
