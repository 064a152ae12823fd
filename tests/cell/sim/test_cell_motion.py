"""Arm motion: IK accuracy, tracking, workspace limits, holding a part through a fast move."""

import numpy as np
import pytest

from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.suction_pick import SuctionPickConfig, plan_suction_pick
from binpick.errors import WorkspaceViolationError
from binpick.geometry.transforms import make_T, rotation_about_axis, rotation_angle_between
from binpick.geometry.transforms import R_TOOL_DOWN as DOWN


def test_sim_cell_implements_the_interfaces(box_cell):
    assert isinstance(box_cell, Cell)
    assert isinstance(box_cell, GroundTruthSource)


def test_ik_reaches_targets_within_1mm_and_half_a_degree(box_cell):
    rng = np.random.default_rng(0)
    b = box_cell.config.bin
    for _ in range(25):
        tilt = rotation_about_axis(rng.normal(size=3), rng.uniform(0, np.radians(35)))
        p = np.r_[b.center_xy_m + rng.uniform(-0.18, 0.18, 2), rng.uniform(0.04, 0.3)]
        T = make_T(DOWN @ tilt, p)
        r = box_cell.ik.solve(T, box_cell.motion.q_bin, 5e-5, 3e-4)
        T_fk = box_cell.ik.forward(r.q)
        assert np.linalg.norm(T_fk[:3, 3] - p) < 1e-3
        assert np.degrees(rotation_angle_between(T_fk[:3, :3], T[:3, :3])) < 0.5


def test_moves_track_the_target_within_1mm_and_half_a_degree(box_cell):
    b = box_cell.config.bin
    T = make_T(DOWN @ rotation_about_axis(np.array([1.0, 0, 0]), np.radians(20)), np.r_[b.center_xy_m, 0.3])
    box_cell.move_tool(T, 0.8)
    T_meas = box_cell.tool_pose()
    assert np.linalg.norm(T_meas[:3, 3] - T[:3, 3]) < 1e-3
    assert np.degrees(rotation_angle_between(T_meas[:3, :3], T[:3, :3])) < 0.5


@pytest.mark.parametrize(
    "target",
    [
        (0.45, 0.205, 0.05),  # inside the +y wall of the bin
        (0.45, 0.0, -0.02),  # below the bin floor
        (1.5, 0.0, 0.4),  # out of the reach box
        (0.0, 0.0, 0.05),  # on the table next to the robot, below the safe height
    ],
)
def test_a_move_outside_the_workspace_is_refused_and_nothing_moves(box_cell, target):
    box_cell.home()
    before, refused = box_cell.tool_pose(), box_cell.refused_moves
    with pytest.raises(WorkspaceViolationError, match="refused"):
        box_cell.move_tool(make_T(DOWN, np.array(target)))
    assert box_cell.refused_moves == refused + 1
    np.testing.assert_allclose(box_cell.tool_pose(), before, atol=1e-4)
    assert box_cell.safety_counters()["workspace_violations"] == 0


def test_a_path_through_a_wall_is_refused_even_if_both_ends_are_fine(box_cell):
    b = box_cell.config.bin
    inside = np.r_[b.center_xy_m[0], b.center_xy_m[1] + 0.15, 0.06]
    box_cell.home()
    box_cell.move_tool(make_T(DOWN, np.r_[inside[:2], 0.3]))
    box_cell.move_tool(make_T(DOWN, inside))
    with pytest.raises(WorkspaceViolationError):  # straight out sideways, through the +y wall
        box_cell.move_tool(make_T(DOWN, np.r_[inside[0], 0.35, 0.06]))
    box_cell.home()


def _clear_flat_candidate(cell):
    cands = [c for c in cell.grasp_candidates() if c.clear and c.tilt_rad < np.radians(10)]
    assert cands, "no clear flat suction site in the test bin"
    return max(cands, key=lambda c: c.point_world[2])


def test_held_part_stays_on_the_cup_through_a_fast_move(box_cell):
    cfg = SuctionPickConfig()
    c = _clear_flat_candidate(box_cell)
    plan = plan_suction_pick(box_cell, c.point_world, c.normal_world, cfg)
    assert plan is not None
    box_cell.home()
    box_cell.move_tool(plan.T_above, 0.8)
    box_cell.move_tool(plan.T_pre, 0.5)
    box_cell.move_tool(plan.T_grasp, 0.05)
    box_cell.set_suction(True)
    box_cell.wait(0.3)
    assert box_cell.vacuum_sealed() and box_cell.held_part() == c.part_id
    lim = box_cell.config.motion
    for xy in [(0.45, 0.0), (0.05, 0.45), (0.6, -0.1)]:  # fast moves at the speed limit
        box_cell.move_tool(make_T(DOWN, np.r_[xy, 0.35]), lim.max_speed_m_s)
        assert box_cell.vacuum_sealed() and box_cell.held_part() == c.part_id
    box_cell.set_suction(False)
    box_cell.wait(0.5)
    assert box_cell.held_part() is None


def test_a_tilted_cup_does_not_seal(box_cell):
    c = _clear_flat_candidate(box_cell)
    box_cell.home()
    n = c.normal_world
    R = DOWN @ rotation_about_axis(np.array([1.0, 0, 0]), np.radians(15))  # 15° off the face normal
    T = make_T(R, c.point_world - 0.001 * n)
    box_cell.move_tool(make_T(R, c.point_world + 0.1 * n), 0.5)
    box_cell.move_tool(T, 0.05)
    box_cell.set_suction(True)
    box_cell.wait(0.3)
    assert not box_cell.vacuum_sealed()
    box_cell.set_suction(False)
    box_cell.move_tool(make_T(R, c.point_world + 0.1 * n), 0.2)


def test_a_cup_half_over_an_edge_does_not_seal(box_cell):
    c = _clear_flat_candidate(box_cell)
    state = next(s for s in box_cell.part_states() if s.id == c.part_id)
    geo = box_cell.part_types[box_cell.part_kind[c.part_id]]
    half = geo.extent_m() / 2
    # Move the cup centre out to the part's edge along its x axis (x is horizontal for a flat part).
    x_axis = state.T_world_part[:3, 0]
    edge = c.point_world + x_axis * float(half[0])
    box_cell.home()
    box_cell.move_tool(make_T(DOWN, edge + np.array([0, 0, 0.1])), 0.5)
    box_cell.move_tool(make_T(DOWN, edge - np.array([0, 0, 0.001])), 0.05)
    box_cell.set_suction(True)
    box_cell.wait(0.3)
    assert not box_cell.vacuum_sealed()
    box_cell.set_suction(False)
    box_cell.move_tool(make_T(DOWN, edge + np.array([0, 0, 0.1])), 0.2)


def test_home_from_a_tilted_pose_falls_back_to_a_joint_move(box_cell):
    from binpick.errors import UnreachableError

    m = box_cell.motion
    b = box_cell.config.bin
    box_cell.move_tool(make_T(DOWN @ rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.radians(30)),
                              np.r_[b.center_xy_m, 0.35]))
    calls = []
    real = m.move_linear

    def refuse_home(T, *a, **k):  # the straight path to home leaves the reach (as from some tilted poses)
        if np.allclose(T, m.T_home):
            calls.append(1)
            raise UnreachableError("no IK solution on the straight path")
        return real(T, *a, **k)

    m.move_linear = refuse_home
    try:
        box_cell.home()
    finally:
        m.move_linear = real
    assert calls and np.linalg.norm(box_cell.tool_pose()[:3, 3] - m.T_home[:3, 3]) < 2e-3
    np.testing.assert_allclose(m.q_cmd, m.q_home)
