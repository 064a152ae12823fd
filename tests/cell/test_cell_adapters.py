"""The cell adapters pass the shared conformance checklist as far as they can: the one-thread wrapper
fully, the folder camera on every check that needs no robot motion and no suction (it has neither)."""

import numpy as np
import pytest

from binpick.cell.conformance.runner import assert_conforms, check_names
from binpick.cell.folder_cell import FolderCell, frame_folders
from binpick.cell.frame_folder import write_frame_folder
from binpick.cell.interface import Cell
from binpick.cell.one_thread import OneThread
from binpick.errors import CellError

pytest.importorskip("mujoco")
from binpick.cell.sim.cell import SimCell  # noqa: E402
from binpick.cell.sim.config import SimCellConfig  # noqa: E402

NO_MOTION = ("protocol", "camera_names", "describe", "describe.cameras", "describe.regions", "tool_pose.rigid",
             "capture.unknown_camera", "time.wait", "suction.off_idempotent",
             "suction.jaw_calls_refused")


def test_one_thread_cell_conforms():
    cell, sim = OneThread.made(lambda: SimCell(SimCellConfig(n_parts=0)))
    try:
        assert isinstance(cell, Cell)
        report = assert_conforms(cell)
        assert len(report.results) == len(check_names(cell))
    finally:
        cell._run(sim.rig.close)
        cell.close()


def test_folder_camera_conforms_without_motion(tmp_path):
    sim = SimCell(SimCellConfig(n_parts=2))
    try:
        desc = sim.describe()
        frames = [sim.capture("overhead") for _ in range(3)]
    finally:
        sim.rig.close()
    for i, f in enumerate(frames):
        write_frame_folder(tmp_path / f"{i:03d}", f)
    cell = FolderCell(frame_folders(tmp_path), desc)
    assert isinstance(cell, Cell)
    captures = tuple(f"capture[{n}]" for n in ("overhead",))
    assert_conforms(cell, allow_motion=False, only=NO_MOTION + captures)
    cell = FolderCell(frame_folders(tmp_path), desc)  # a fresh replay, from the first frame
    replayed = [cell.capture("overhead") for _ in range(4)]
    np.testing.assert_array_equal(replayed[0].rgb, frames[0].rgb)
    np.testing.assert_array_equal(replayed[1].depth_m, frames[1].depth_m)
    np.testing.assert_array_equal(replayed[3].rgb, frames[0].rgb)  # it cycles
    with pytest.raises(CellError, match="no recorded frames"):
        cell.capture("wrist_left")
    with pytest.raises(CellError, match="no robot"):
        cell.move_tool(np.eye(4))
