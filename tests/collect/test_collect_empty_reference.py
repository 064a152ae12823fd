"""The empty-bin reference captured in the cell: the parts taken out for the shots and put back, saved and
loaded, and the check that uses it telling a full bin from an empty one."""

import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.empty_reference import (
    capture_empty_reference,
    load_empty_reference,
    save_empty_reference,
)
from binpick.errors import DatasetError
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.stages import StageContext
from binpick.stages.empty_bin import EmptyBinCheck
from binpick.wiring.sim import sim_workcell


def test_reference_round_trip_and_check(tmp_path):
    work = sim_workcell(SimCellConfig(parts=("cuboid",), n_parts=3, light="weak"))
    before = {p.id: p.T_world_part.copy() for p in work.labels.part_states()}
    refs = capture_empty_reference(work.cell, work.stager)
    after = {p.id: p.T_world_part for p in work.labels.part_states()}
    assert set(refs) == {"overhead"} and all(np.allclose(before[i], after[i]) for i in before)  # put back
    save_empty_reference(tmp_path / "ref", refs)
    loaded = load_empty_reference(tmp_path / "ref")
    assert np.array_equal(loaded["overhead"].depth_m, refs["overhead"].depth_m)
    assert loaded["overhead"].intrinsics == refs["overhead"].intrinsics
    check = EmptyBinCheck(loaded, work.cell.describe().bin)
    ctx = StageContext(work.cell, AvoidList(AvoidConfig()))
    assert check.is_empty(ctx)[0] is False
    for pid in work.stager.part_ids():
        work.stager.remove_part(pid)
    assert check.is_empty(ctx)[0] is True


def test_a_missing_reference_names_the_fix(tmp_path):
    with pytest.raises(DatasetError, match="capture one"):
        load_empty_reference(tmp_path)
