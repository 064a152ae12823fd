"""A top-down jaw grasp from an overhead pixel and an image angle, in the cell (seed 003 §III-C)."""

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig, ToolGeometry
from binpick.control.jaw_grasp import (
    JawGraspConfig,
    closing_axis,
    execute_jaw_grasp,
    grasp_and_lift,
    jaw_grasp_pose,
    plan_jaw_grasp,
)
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.perception.grasp_pose import surface_point

CFG = JawGraspConfig()


@pytest.fixture(scope="module")
def cell() -> SimCell:
    return SimCell(SimCellConfig(parts=("shaver_handle",), n_parts=1, seed=0, tool=ToolGeometry(kind="jaw")))


def _bar_pixel_and_angle(cell: SimCell, yaw: float) -> tuple[np.ndarray, float, object]:
    cell.place_part(1, (0.45, 0.0), yaw)
    cell.home()
    frame = cell.capture("overhead")
    T = cell.part_states()[0].T_world_part
    ends = transform_points(invert_T(frame.T_base_camera), np.stack([T[:3, 3], T[:3, 3] + 0.05 * T[:3, 0]]))
    uv = project_points(ends, frame.intrinsics)
    d = uv[1] - uv[0]
    return uv[0], float(np.arctan2(d[1], d[0])), frame  # the bar's long axis in the image


def test_closing_axis_follows_the_image_angle(cell):
    uv, along, frame = _bar_pixel_and_angle(cell, 0.7)
    point = surface_point(frame, uv)
    axis = closing_axis(along, uv, frame.intrinsics, frame.T_base_camera, point)
    bar = cell.part_states()[0].T_world_part[:3, 0]
    assert abs(float(axis @ bar)) > 0.99  # the image direction of the bar is the bar's direction
    assert abs(float(axis @ frame.T_base_camera[:3, 2])) < 1e-9  # perpendicular to the optical axis
    assert point[2] == pytest.approx(0.026, abs=0.003)  # the bar's top: 10 mm floor + 16 mm


def test_across_the_bar_holds_and_along_it_does_not(cell):
    results = {}
    for name, turn in (("across", np.pi / 2), ("along", 0.0)):
        uv, along, frame = _bar_pixel_and_angle(cell, -0.4)
        point = surface_point(frame, uv)
        axis = closing_axis(along + turn, uv, frame.intrinsics, frame.T_base_camera, point)
        grasp = plan_jaw_grasp(cell, point, frame.T_base_camera[:3, 2], axis, cell.config.bin.floor_thickness_m,
                               CFG)
        assert grasp is not None
        assert grasp.T_grasp[2, 3] >= cell.config.bin.floor_thickness_m + CFG.floor_clearance_m - 1e-9
        cell.move_tool(grasp.T_pre)
        results[name] = grasp_and_lift(cell, grasp, CFG)
        cell.open_jaws()
        cell.home()
    assert results["across"].success and results["across"].reason == "held"
    assert not results["along"].success and results["along"].reason == "no_grip"


def test_a_whole_pick_ends_in_the_tray(cell):
    uv, along, frame = _bar_pixel_and_angle(cell, 1.2)
    point = surface_point(frame, uv)
    axis = closing_axis(along + np.pi / 2, uv, frame.intrinsics, frame.T_base_camera, point)
    grasp = plan_jaw_grasp(cell, point, frame.T_base_camera[:3, 2], axis, cell.config.bin.floor_thickness_m, CFG)
    out = execute_jaw_grasp(cell, grasp, CFG)
    assert out.success and out.reason == "picked", out
    cell.wait(1.0)
    assert cell.part_states()[0].status == "in_tray"


def test_pose_axes():
    T = jaw_grasp_pose(np.array([0.4, 0.0, 0.05]), np.array([0.0, 0.0, -1.0]), np.array([1.0, 1.0, 0.3]))
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1])
    np.testing.assert_allclose(T[:3, 0], np.array([1.0, 1.0, 0.0]) / np.sqrt(2))
    with pytest.raises(ValueError):
        jaw_grasp_pose(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]))
