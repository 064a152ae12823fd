"""Suction pick planning: the guarded descent's over-travel stays inside the workspace."""

from types import SimpleNamespace

import numpy as np

from binpick.cell.workspace import Box, WorkspaceLimits
from binpick.control.suction_pick import _descent_end
from binpick.geometry.transforms import R_align_z, make_T

BIN = Box((0.215, -0.185, 0.01), (0.685, 0.185, 0.18))
CELL = SimpleNamespace(workspace=WorkspaceLimits(Box((-1, -1, 0), (1, 1, 1)), 0.18, (("bin", BIN),)))


def _grasp(xy, tilt_towards_minus_x_deg):
    t = np.radians(tilt_towards_minus_x_deg)
    normal = np.array([np.sin(t), 0.0, np.cos(t)])  # a part leaning on the -x wall faces +x
    return make_T(R_align_z(-normal), np.r_[xy, 0.06])


def test_full_over_travel_in_the_open():
    T = _grasp((0.45, 0.0), 0.0)
    np.testing.assert_allclose(_descent_end(CELL, T, 0.03)[:3, 3], T[:3, 3] + [0.0, 0.0, -0.03])


def test_over_travel_is_shortened_at_a_wall():
    T = _grasp((0.222, 0.0), 25.0)  # 7 mm from the zone's edge, descending towards the wall
    end = _descent_end(CELL, T, 0.03)
    travel = np.linalg.norm(end[:3, 3] - T[:3, 3])
    assert 0.0 <= travel < 0.03
    assert CELL.workspace.allowed(end[:3, 3][None])[0]
