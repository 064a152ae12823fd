"""The parallel-jaw tool of the simulated cell: grasps with ground truth, the grip check, tool-kind errors.

The grasp helper here is a test's, not a controller: it knows the part's pose
exactly, stages the arm above it (``teleport_tool``), descends with the
cell's own motion, guarded like a wrist force sensor (it stops when a finger
pushes on something), closes, lifts and asks the grip sensor.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from binpick.cell.interface import Cell
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig, ToolGeometry
from binpick.cell.sim.staging import teleport_tool
from binpick.config_override import apply_overrides
from binpick.errors import ConfigError, SettingHint, UnknownNameError
from binpick.geometry.transforms import make_T

BAR = "shaver_handle"  # 120 x 16 x 16 mm
GRASP_TCP_Z_M = 0.012  # finger tips 2 mm above the bin floor (its top is at 10 mm)
LIFT_M = 0.10
GUARD_FORCE_N = 2.0


def _jaw_config(**tool) -> SimCellConfig:
    return SimCellConfig(parts=(BAR,), n_parts=1, seed=0, tool=ToolGeometry(kind="jaw", **tool))


@pytest.fixture(scope="module")
def jaw_cell() -> SimCell:
    return SimCell(_jaw_config())


def _R_down_closing_along(direction_xy: np.ndarray) -> np.ndarray:
    """Tool pointing down (+z to −z world) with its closing axis (x) along ``direction_xy``."""
    x = np.r_[direction_xy[:2], 0.0] / np.linalg.norm(direction_xy[:2])
    z = np.array([0.0, 0.0, -1.0])
    return np.column_stack([x, np.cross(z, x), z])


def grasp_with_truth(cell: SimCell, xy_m: tuple[float, float], yaw_rad: float, across: bool) -> dict:
    """Lay the bar at ``xy_m``/``yaw_rad``, grasp it at its centre and lift ``LIFT_M``.

    ``across``: the jaws close across the bar's long axis (16 mm between the pads),
    else along it (120 mm: more than the 85 mm stroke).
    """
    cell.open_jaws()
    cell.place_part(1, xy_m, yaw_rad)
    T_part = cell.part_states()[0].T_world_part
    axis = T_part[:3, 0]  # the bar's long axis
    closing = np.array([-axis[1], axis[0]]) if across else axis[:2]
    R = _R_down_closing_along(closing)
    xy = T_part[:2, 3]
    assert teleport_tool(cell, make_T(R, np.r_[xy, GRASP_TCP_Z_M + 0.10])) is not None
    cell.wait(0.1)
    guarded = cell.move_tool_until_contact(make_T(R, np.r_[xy, GRASP_TCP_Z_M]), 0.1, GUARD_FORCE_N)
    cell.close_jaws()
    closed_m, z_before = cell.jaw_opening_m(), T_part[2, 3]
    squeeze = cell.jaw.read().pad_force_n
    cell.move_tool(make_T(R, np.r_[xy, GRASP_TCP_Z_M + LIFT_M]), 0.25)
    cell.wait(0.3)
    out = {"held": cell.grip_held(), "held_part": cell.held_part(), "closed_m": closed_m, "guarded": guarded,
           "squeeze_n": squeeze, "dz_m": cell.part_states()[0].T_world_part[2, 3] - z_before}
    cell.open_jaws()
    return out


# ------------------------------------------------------------------ grasps

def test_a_crosswise_grasp_lifts_the_bar_and_the_grip_check_says_held(jaw_cell):
    r = grasp_with_truth(jaw_cell, (0.47, 0.03), 0.4, across=True)
    assert not r["guarded"]  # the open jaws straddle the bar: nothing touched on the way down
    assert 0.0145 < r["closed_m"] < 0.0162  # 16 mm, less the pads' sub-millimetre give
    assert r["held"] and r["held_part"] == 1
    assert r["dz_m"] > LIFT_M - 0.005
    f = jaw_cell.config.tool.jaw_force_n
    assert all(0.5 * f < s < 1.05 * f for s in r["squeeze_n"])  # the force limit bounds the squeeze


def test_jaws_along_the_bar_do_not_fit_and_the_grip_check_says_not_held(jaw_cell):
    r = grasp_with_truth(jaw_cell, (0.43, -0.02), -1.1, across=False)
    assert r["guarded"]  # the finger tips came down on the bar's top
    assert not r["held"] and r["held_part"] is None
    assert r["dz_m"] < 0.01


def test_closing_on_nothing_reads_not_held(jaw_cell):
    jaw_cell.place_part(1, (0.40, 0.08), 0.0)
    R = _R_down_closing_along(np.array([1.0, 0.0]))
    assert teleport_tool(jaw_cell, make_T(R, np.array([0.52, -0.08, 0.08]))) is not None
    jaw_cell.close_jaws()
    assert jaw_cell.jaw_opening_m() < 0.001
    assert not jaw_cell.grip_held() and jaw_cell.held_part() is None
    jaw_cell.open_jaws()
    assert jaw_cell.jaw_opening_m() == pytest.approx(jaw_cell.config.tool.jaw_max_opening_m, abs=5e-4)


def test_set_jaw_opening_reaches_the_width_and_refuses_one_outside_the_stroke(jaw_cell):
    jaw_cell.set_jaw_opening(0.05)
    assert jaw_cell.jaw_opening_m() == pytest.approx(0.05, abs=5e-4)
    with pytest.raises(ConfigError, match="jaw_max_opening_m"):
        jaw_cell.set_jaw_opening(0.2)
    jaw_cell.open_jaws()


def test_a_gripper_that_does_not_shut_lets_a_thin_handle_through():
    # Seed 003: "the gripper still has a distance when it is closed … [the shaver's] handle is too thin".
    cell = SimCell(_jaw_config(jaw_min_opening_m=0.02))
    r = grasp_with_truth(cell, (0.45, 0.0), 0.2, across=True)
    assert r["closed_m"] == pytest.approx(0.02, abs=5e-4)
    assert not r["held"] and r["dz_m"] < 0.01


# ------------------------------------------------------ interface and config

def test_the_jaw_cell_implements_the_interface_with_a_six_joint_ik(jaw_cell):
    assert isinstance(jaw_cell, Cell) and jaw_cell.tool_kind == "jaw"
    assert jaw_cell.ik.model.nq == 6  # the fingers' slides stay out of the arm's IK


def test_a_reachable_jaw_pose_keeps_its_closing_axis(jaw_cell):
    R = _R_down_closing_along(np.array([np.cos(0.7), np.sin(0.7)]))
    T = make_T(R, np.array([0.45, 0.0, 0.10]))
    found = jaw_cell.reachable_tool_pose(T)
    assert found is not None
    assert abs(found[:3, 0] @ R[:, 0]) == pytest.approx(1.0, abs=1e-9)  # the same line, either way round


@pytest.mark.parametrize("call", [lambda c: c.set_suction(True), lambda c: c.vacuum_sealed(),
                                  lambda c: c.move_tool_until_sealed(c.tool_pose())])
def test_suction_calls_on_a_jaw_cell_name_the_tool_and_the_switch(jaw_cell, call):
    with pytest.raises(ConfigError) as info:
        call(jaw_cell)
    msg = str(info.value)
    assert "jaw" in msg and "(tool.kind=suction)" in msg and "\n" not in msg and "--" not in msg
    assert info.value.hint == SettingHint("tool.kind", "suction", "cell")


def test_jaw_calls_on_a_suction_cell_name_the_tool_and_the_switch():
    cell = SimCell(SimCellConfig(parts=("cuboid",), n_parts=0))
    assert cell.tool_kind == "suction"
    for call in (cell.close_jaws, cell.open_jaws, cell.grip_held, cell.jaw_opening_m,
                 lambda: cell.set_jaw_opening(0.03)):
        with pytest.raises(ConfigError) as info:
            call()
        assert "suction" in str(info.value) and "(tool.kind=jaw)" in str(info.value)
        assert info.value.hint == SettingHint("tool.kind", "jaw", "cell")


def test_the_default_tool_is_suction_and_the_kind_is_overridable():
    assert SimCellConfig().tool.kind == "suction" and ToolGeometry().kind == "suction"
    cfg = apply_overrides(SimCellConfig(), ["tool.kind=jaw", "tool.jaw_force_n=20"])
    assert cfg.tool.kind == "jaw" and cfg.tool.jaw_force_n == 20.0
    assert dataclasses.replace(cfg.tool, kind="suction") == dataclasses.replace(ToolGeometry(), jaw_force_n=20.0)
    with pytest.raises(UnknownNameError, match="jaw, suction"):
        apply_overrides(SimCellConfig(), ["tool.kind=vacuum"])
    with pytest.raises(ConfigError, match="jaw_min_opening_m"):
        ToolGeometry(kind="jaw", jaw_min_opening_m=0.1)


def test_restore_state_puts_the_world_back_after_a_grasp(jaw_cell):
    from binpick.cell.sim.staging import restore_state, save_state

    jaw_cell.place_part(1, (0.45, 0.0), 0.3)
    before = jaw_cell.part_states()[0].T_world_part.copy()
    state = save_state(jaw_cell)
    r = grasp_with_truth(jaw_cell, (0.45, 0.0), 0.3, across=True)
    assert r["held"]  # the grasp moved the bar
    restore_state(jaw_cell, state)
    np.testing.assert_allclose(jaw_cell.part_states()[0].T_world_part, before, atol=1e-9)
    assert jaw_cell.jaw_opening_m() == pytest.approx(jaw_cell.config.tool.jaw_max_opening_m, abs=1e-6)
    assert jaw_cell.part_states()[0].status == "in_bin"
