"""The UR driver on the dry-run transport: pose conversions, refusals that send nothing, command sequences,
the guarded move on the vacuum switch, protective stops and recovery."""

import numpy as np
import pytest

from binpick.cell.hardware.ur_dry_run import DryRunTransport
from binpick.cell.hardware.ur_robot import URConfig, URRobot, T_from_ur_pose, ur_pose_from_T
from binpick.cell.workspace import Box, limits_over_regions
from binpick.errors import (CellError, ConfigError, ProtectiveStopError, UnknownNameError, UnreachableError,
                            WorkspaceViolationError)
from binpick.geometry.transforms import rotation_about_axis

HOME_Q = (0.0, -1.571, 1.571, -1.571, -1.571, 0.0)
FLOOR_Z = 0.02
WS = limits_over_regions(Box((0.1, -0.5, 0.0), (0.8, 0.5, 0.7)), 0.2,
                         (("bin", (0.5, 0.0), (0.3, 0.2), FLOOR_Z), ("tray", (0.3, 0.35), (0.2, 0.1), 0.01)), 0.018,
                         0.005)


def down(x, y, z, yaw=0.0):
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0]) @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), yaw)
    T[:3, 3] = [x, y, z]
    return T


def robot(digital_in=None, **cfg):
    home = ur_pose_from_T(down(0.5, 0.0, 0.4))
    x = DryRunTransport(HOME_Q, home, digital_in=digital_in)
    return URRobot(x, WS, URConfig(**cfg)), x


def sent(x, name=None):
    return [c for c in x.sent if name is None or c.name == name]


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, np.pi - 1e-9])
def test_ur_pose_round_trip(yaw):
    T = down(0.4, -0.1, 0.3, yaw)
    np.testing.assert_allclose(T_from_ur_pose(ur_pose_from_T(T)), T, atol=1e-9)
    # pointing straight down is a half turn about x: UR axis-angle (π, 0, 0)
    np.testing.assert_allclose(np.abs(ur_pose_from_T(down(0, 0, 0))[3:]), [np.pi, 0, 0], atol=1e-9)


def test_move_sends_one_linear_move_in_metres_and_axis_angle():
    r, x = robot()
    T = down(0.5, 0.05, 0.3, 0.4)
    r.move_tool(T, speed_m_s=0.1)
    (cmd,) = sent(x, "moveL")
    np.testing.assert_allclose(cmd.args[0], ur_pose_from_T(T), atol=1e-12)
    assert cmd.args[1:] == (0.1, URConfig().accel_m_s2, False)
    np.testing.assert_allclose(r.tool_pose(), T, atol=1e-9)
    assert r.time_s() == pytest.approx(np.hypot(0.05, 0.1) / 0.1, rel=1e-6)  # the path at 100 mm/s


@pytest.mark.parametrize("target, why", [
    (down(0.5, 0.0, 0.9), "outside the reach box"),        # above the reach box
    (down(0.75, 0.0, 0.05), "below the safe height"),       # low, beside the bin
    (down(0.5, 0.0, 0.0), "below the safe height"),         # through the bin's floor
])
def test_moves_outside_the_workspace_are_refused_before_anything_is_sent(target, why):
    r, x = robot()
    before = r.tool_pose()
    with pytest.raises(WorkspaceViolationError, match=why):
        r.move_tool(target)
    with pytest.raises(WorkspaceViolationError):
        r.move_tool_until_sealed(target)
    assert sent(x) == []
    np.testing.assert_allclose(r.tool_pose(), before)


def test_a_path_through_a_wall_is_refused_even_when_both_ends_are_allowed():
    r, x = robot()
    r.move_tool(down(0.5, 0.0, 0.1))  # low in the bin
    n = len(x.sent)
    with pytest.raises(WorkspaceViolationError):
        r.move_tool(down(0.3, 0.35, 0.05))  # low in the tray: the straight line crosses both walls
    assert len(x.sent) == n


def test_unreachable_and_unsafe_poses_are_refused():
    r, x = robot()
    x.reach_m = (0.15, 0.45)
    with pytest.raises(UnreachableError, match="no joint configuration"):
        r.move_tool(down(0.5, 0.2, 0.3))
    x.reach_m, x.safety_box_m = (0.0, 9.0), ((0.0, -1.0, 0.25), (1.0, 1.0, 1.0))
    with pytest.raises(UnreachableError, match="safety limits"):
        r.move_tool(down(0.5, 0.0, 0.1))
    assert sent(x) == []
    assert r.reachable_tool_pose(down(0.5, 0.0, 0.1)) is None
    assert r.reachable_tool_pose(down(0.5, 0.0, 0.3)) is not None
    assert r.reachable_tool_pose(down(0.5, 0.0, 0.9)) is None  # outside the workspace


def test_reachable_tool_pose_turns_only_about_the_tool_axis():
    r, x = robot()
    T = down(0.5, 0.0, 0.3)
    x.getInverseKinematicsHasSolution = lambda pose: abs(T_from_ur_pose(pose)[0, 0] - np.cos(np.pi / 3)) < 1e-6
    got = r.reachable_tool_pose(T)
    assert got is not None
    np.testing.assert_allclose(got[:3, 3], T[:3, 3])
    np.testing.assert_allclose(got[:3, 2], T[:3, 2], atol=1e-9)
    assert r.reachable_tool_pose(T, yaw_search=False) is None


def seal_on_floor(input_id, pose, outputs):
    """The vacuum switch (tool input 16) reads sealed with the valve open and the lip on the floor."""
    return input_id == 16 and outputs.get(("tool", 0), False) and pose[2] <= FLOOR_Z + 1e-4


def test_guarded_move_stops_on_the_vacuum_switch():
    r, x = robot(seal_on_floor)
    r.move_tool(down(0.5, 0.0, 0.1))
    r.set_suction(True)
    assert sent(x, "setDigitalOut")[-1].args == ("tool", 0, True)
    assert not r.vacuum_sealed()
    sealed = r.move_tool_until_sealed(down(0.5, 0.0, FLOOR_Z - 0.004))
    assert sealed and r.vacuum_sealed()
    z = r.tool_pose()[2, 3]
    assert FLOOR_Z - 0.0006 <= z <= FLOOR_Z + 1e-9  # stopped within one poll of the switch
    names = [c.name for c in x.sent]
    assert names[-2:] == ["moveL", "stopL"] and sent(x, "moveL")[-1].args[3] is True  # asynchronous
    r.set_suction(False)
    assert not r.vacuum_sealed()


def test_guarded_move_without_a_seal_ends_at_its_target():
    r, x = robot()
    r.move_tool(down(0.5, 0.0, 0.1))
    r.set_suction(True)
    assert r.move_tool_until_sealed(down(0.5, 0.0, FLOOR_Z)) is False
    assert r.tool_pose()[2, 3] == pytest.approx(FLOOR_Z)
    assert "stopL" not in [c.name for c in x.sent]


def test_vacuum_reads_unsealed_with_the_valve_closed_and_active_low_switches():
    r, _ = robot(lambda i, p, o: True)
    assert not r.vacuum_sealed()  # valve closed
    r.set_suction(True)
    assert r.vacuum_sealed()
    r, _ = robot(lambda i, p, o: False, vacuum_active_high=False)
    r.set_suction(True)
    assert r.vacuum_sealed()


def test_home_lifts_out_of_the_bin_before_the_joint_move():
    r, x = robot()
    r.move_tool(down(0.5, 0.0, 0.1))
    r.home()
    moves = [c.name for c in x.sent]
    assert moves[-2:] == ["moveL", "moveJ"]
    assert sent(x, "moveL")[-1].args[0][2] == pytest.approx(WS.low_z_m + 0.01)
    assert sent(x, "moveJ")[-1].args[0] == list(HOME_Q)
    np.testing.assert_allclose(r.tool_pose(), down(0.5, 0.0, 0.4), atol=1e-9)


def test_protective_stop_raises_and_recover_unlocks_and_homes():
    r, x = robot()
    x.protective_stop_next_move()
    with pytest.raises(ProtectiveStopError, match="protective stop"):
        r.move_tool(down(0.5, 0.0, 0.2))
    assert x.isProtectiveStopped()
    assert r.tool_pose()[2, 3] == pytest.approx(0.3)  # stopped half-way
    r.set_suction(True)
    r.recover()
    assert not x.isProtectiveStopped()
    names = [c.name for c in x.sent]
    assert names[names.index("unlockProtectiveStop"):] == ["unlockProtectiveStop", "setDigitalOut", "moveJ"]
    assert not r.vacuum_sealed()


def test_config_is_checked():
    with pytest.raises(UnknownNameError, match="valid digital output banks: configurable, standard, tool"):
        URConfig(suction_bank="analog")
    with pytest.raises(ConfigError, match="6 joint positions"):
        URConfig(home_joints_rad=(0.0, 1.0))
    with pytest.raises(ConfigError, match="speed_m_s must be positive"):
        URConfig(speed_m_s=0)


def test_a_refused_controller_command_is_an_error():
    r, x = robot()
    x.setDigitalOut = lambda *a: False
    with pytest.raises(CellError, match="refused"):
        r.set_suction(True)


def test_the_real_transport_without_ur_rtde_names_the_extra():
    pytest.importorskip  # noqa: B018 — documentation: ur_rtde is an optional extra, absent here
    try:
        import rtde_control  # noqa: F401
    except ImportError:
        from binpick.cell.hardware.ur_transport import RtdeTransport
        with pytest.raises(ConfigError, match=r"pip install 'binpick\[ur\]'"):
            RtdeTransport("192.0.2.1")
    else:
        pytest.skip("ur_rtde is installed; connecting needs a robot")
