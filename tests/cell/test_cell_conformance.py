"""The Cell conformance checklist on the simulated cell (suction, jaw, protocol-only), and on broken cells.

Small cells (no parts, or one) keep the file quick: a whole checklist run is
about a second and a half of wall time.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Protocol, runtime_checkable

import numpy as np
import pytest

from binpick.cell.conformance.poses import rigid_transform_problem
from binpick.cell.conformance.runner import assert_conforms, check_cell, check_names
from binpick.cell.interface import Cell, Frame
from binpick.cell.protocol_only import CELL_MEMBERS, ProtocolOnly, protocol_members
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig, ToolGeometry
from binpick.errors import UnknownNameError


@pytest.fixture(scope="module")
def suction_cell() -> SimCell:
    return SimCell(SimCellConfig(n_parts=0))


@pytest.fixture(scope="module")
def jaw_cell() -> SimCell:
    return SimCell(SimCellConfig(n_parts=0, tool=ToolGeometry(kind="jaw")))


# ------------------------------------------------------------------- the sim passes
def test_suction_sim_cell_conforms(suction_cell: SimCell) -> None:
    report = assert_conforms(suction_cell)
    names = [r.name for r in report.results]
    assert names == list(check_names(suction_cell))
    assert {"capture[overhead]", "workspace.refuse_through_wall", "suction.guarded_floor_seal"} <= set(names)
    assert not any(r.skipped for r in report.results)
    # The sim's pressure switch reads sealed only on a part, not on the bare floor (see the report).
    assert "unsealed" in report.result("suction.guarded_floor_seal").detail


def test_jaw_sim_cell_conforms(jaw_cell: SimCell) -> None:
    report = assert_conforms(jaw_cell)
    assert {"jaw.open", "jaw.close_free_air", "jaw.suction_calls_refused"} <= {r.name for r in report.results}
    assert not any(r.name.startswith("suction.") for r in report.results)
    assert jaw_cell.jaw_opening_m() == pytest.approx(jaw_cell.tool.jaw_max_opening_m, abs=0.003)  # left open


def test_protocol_only_sim_cell_conforms() -> None:
    cell = SimCell(SimCellConfig(n_parts=1))
    assert_conforms(ProtocolOnly(cell))
    assert not cell.vacuum_sealed()
    assert np.allclose(cell.tool_pose()[:3, 3], cell.motion.T_home[:3, 3], atol=1e-3)  # left at home


def test_without_motion_skips_the_moving_checks(suction_cell: SimCell) -> None:
    report = check_cell(suction_cell, allow_motion=False)
    assert report.passed, report.summary()
    skipped = {r.name for r in report.results if r.skipped}
    assert {"home.inside_workspace", "workspace.refuse_below_safe_height", "suction.guarded_floor_seal"} <= skipped
    assert "capture[overhead]" not in skipped


def test_unknown_check_name_lists_the_checks(suction_cell: SimCell) -> None:
    with pytest.raises(UnknownNameError, match="capture\\[overhead\\]"):
        check_cell(suction_cell, only=["capture[nowhere]"])


def test_rigid_transform_problem() -> None:
    assert rigid_transform_problem(np.eye(4)) is None
    assert "shape" in rigid_transform_problem(np.eye(3))
    assert "reflection" in rigid_transform_problem(np.diag([1.0, 1.0, -1.0, 1.0]))
    assert "orthonormal" in rigid_transform_problem(np.diag([2.0, 1.0, 1.0, 1.0]))
    assert "last row" in rigid_transform_problem(np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]))


# ------------------------------------------------------------------- ProtocolOnly
def test_protocol_only_hides_everything_but_the_protocol(suction_cell: SimCell) -> None:
    view = ProtocolOnly(suction_cell)
    assert isinstance(view, Cell)
    for name in ("config", "model", "part_states", "reset", "place_part", "_workspace", "tool"):
        assert hasattr(suction_cell, name)
        with pytest.raises(AttributeError, match=f"'{name}': only the Cell protocol is available") as e:
            getattr(view, name)
        assert "\n" not in str(e.value) and "capture" in str(e.value) and "move_tool" in str(e.value)
    with pytest.raises(AttributeError):
        view.tool_kind = "jaw"  # type: ignore[misc]
    assert sorted(dir(view)) == sorted(CELL_MEMBERS)


def test_protocol_only_forwards_the_protocol(suction_cell: SimCell) -> None:
    view = ProtocolOnly(suction_cell)
    assert view.camera_names == suction_cell.camera_names
    assert view.workspace is suction_cell.workspace
    assert view.tool_kind == "suction"
    assert view.describe() is suction_cell.describe()
    assert np.array_equal(view.tool_pose(), suction_cell.tool_pose())
    t0 = view.time_s()
    view.wait(0.04)
    assert suction_cell.time_s() == pytest.approx(t0 + 0.04)
    assert isinstance(view.capture("wrist_center"), Frame)
    assert view.capture.__doc__ == Cell.capture.__doc__
    with pytest.raises(TypeError, match="not a Cell"):
        ProtocolOnly(object())  # type: ignore[arg-type]


def test_protocol_members_follow_the_protocol() -> None:
    @runtime_checkable
    class Small(Protocol):
        @property
        def name(self) -> str: ...

        def go(self, x: float) -> None: ...

    assert protocol_members(Small) == ("go", "name")
    assert {"camera_names", "workspace", "tool_kind", "capture", "move_tool", "time_s"} <= set(CELL_MEMBERS)
    assert "part_states" not in CELL_MEMBERS
    for name in CELL_MEMBERS:  # every member declared on the wrapper class itself
        assert name in vars(ProtocolOnly)


# ------------------------------------------------------------------- broken cells fail the named check
class _MovesBeforeChecking(SimCell):
    """Starts every move with a 2 cm step towards its target, and only then checks the workspace."""

    def move_tool(self, T_base_tool: np.ndarray, speed_m_s: float | None = None) -> None:
        T = np.asarray(T_base_tool, float)
        step = self.tool_pose()
        d = T[:3, 3] - step[:3, 3]
        step[:3, 3] += 0.02 * d / max(np.linalg.norm(d), 1e-9)
        if self.workspace.violation(step[:3, 3][None]) is None:
            super().move_tool(step, speed_m_s)
        super().move_tool(T, speed_m_s)


def test_a_cell_that_moves_before_checking_fails_the_refusal_checks() -> None:
    names = ["workspace.refuse_below_safe_height", "workspace.refuse_outside_reach"]
    report = check_cell(_MovesBeforeChecking(SimCellConfig(n_parts=0)), only=names)
    assert [r.name for r in report.failures] == names
    for name in names:
        moved = re.search(r"raised WorkspaceViolationError but the tool moved ([0-9.]+) mm", report.result(name).detail)
        assert moved and float(moved.group(1)) > 15.0  # the 2 cm step, as measured
    assert report.result("final_state").passed  # brought back home


def _broken_frame(f: Frame, how: str) -> Frame:
    if how == "half_size":
        return dataclasses.replace(f, rgb=np.ascontiguousarray(f.rgb[::2, ::2]))
    if how == "depth_mm":
        return dataclasses.replace(f, depth_m=f.depth_m * 1000.0)
    return dataclasses.replace(f, stamp_s=f.stamp_s + 1.0)


class _BadOverheadFrames(SimCell):
    """Delivers overhead frames broken in one way (``how``)."""

    how = "half_size"

    def capture(self, camera: str) -> Frame:
        f = super().capture(camera)
        return _broken_frame(f, self.how) if camera == "overhead" else f


@pytest.mark.parametrize(("how", "message"), [
    ("half_size", "rgb shape (240, 320, 3) is not (480, 640, 3)"),
    ("depth_mm", "millimetres instead of metres"),
    ("stamp", "is not the cell's time at capture"),
])
def test_a_cell_with_bad_frames_fails_its_capture_check(how: str, message: str) -> None:
    cell = _BadOverheadFrames(SimCellConfig(n_parts=0))
    cell.how = how
    report = check_cell(cell, only=["capture[overhead]", "capture[wrist_left]"])
    assert [r.name for r in report.failures] == ["capture[overhead]"]
    assert message in report.result("capture[overhead]").detail
    with pytest.raises(AssertionError, match="capture\\[overhead\\]"):
        assert_conforms(cell, only=["capture[overhead]"])


class _ChecksOnlyTheEnd(SimCell):
    """Checks a move's target against the workspace, not its path: it drives through walls."""

    def _check_path(self, points_m: np.ndarray) -> None:
        super()._check_path(np.asarray(points_m)[-1:])


def test_a_cell_that_checks_only_the_target_fails_the_wall_check() -> None:
    report = check_cell(_ChecksOnlyTheEnd(SimCellConfig(n_parts=0)), only=["workspace.refuse_through_wall"])
    assert [r.name for r in report.failures] == ["workspace.refuse_through_wall"]
    assert "through the walls" in report.failures[0].detail
    assert "did not raise WorkspaceViolationError" in report.failures[0].detail
