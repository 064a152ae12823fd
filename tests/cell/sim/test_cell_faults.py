"""The simulated cell's injected faults that raise: failed and timed-out captures, protective stops that
hold until recover(); each is logged in the cell's fault log (ground truth for benches)."""

import dataclasses

import numpy as np
import pytest

pytest.importorskip("mujoco")

from binpick.cell.sim.cell import SimCell  # noqa: E402
from binpick.cell.sim.config import FaultConfig, SimCellConfig  # noqa: E402
from binpick.errors import CellError, ProtectiveStopError  # noqa: E402


@pytest.fixture(scope="module")
def cell():
    c = SimCell(SimCellConfig(n_parts=0))
    yield c
    c.rig.close()


def with_faults(cell, **kw):
    cell.config = dataclasses.replace(cell.config, faults=FaultConfig(**kw))


def test_failed_and_timed_out_captures_raise_and_are_logged(cell):
    with_faults(cell, capture_failure_rate=1.0, capture_timeout_s=0.5)
    n = len(cell.fault_log)
    messages, waited = [], []
    for _ in range(6):
        t0 = cell.time_s()
        with pytest.raises(CellError) as e:
            cell.capture("overhead")
        messages.append(str(e.value))
        waited.append(cell.time_s() - t0)
    assert [f["kind"] for f in cell.fault_log[n:]] == ["capture_failure"] * 6
    timed_out = ["timed out" in m for m in messages]
    assert any(timed_out) and not all(timed_out)
    assert all((w >= 0.5) == t for w, t in zip(waited, timed_out))
    with_faults(cell)
    assert cell.capture("overhead").rgb.ndim == 3


def test_a_protective_stop_holds_until_recover(cell):
    cell.home()
    T0 = cell.tool_pose()
    T = T0.copy()
    T[2, 3] -= 0.1
    with_faults(cell, protective_stop_rate=1.0)
    with pytest.raises(ProtectiveStopError, match="protective stop"):
        cell.move_tool(T)
    assert cell.fault_log[-1]["kind"] == "protective_stop"
    z = cell.tool_pose()[2, 3]
    assert T[2, 3] + 0.03 < z < T0[2, 3] - 0.03  # about half-way down
    with_faults(cell)
    for move in (lambda: cell.move_tool(T), cell.home):
        with pytest.raises(ProtectiveStopError, match="recover"):
            move()
    cell.recover()
    np.testing.assert_allclose(cell.tool_pose()[:3, 3], T0[:3, 3], atol=0.003)
    cell.move_tool(T)  # moving again
    cell.home()
