"""Capture-folder bookkeeping: fingerprints, claiming a folder, the cell's record, config checks."""

import json

import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.records import (
    cell_record,
    check_lights,
    check_range,
    claim_folder,
    fingerprint,
    intrinsics_dict,
    rounded,
)
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics
from binpick.wiring.sim import sim_workcell


def test_fingerprint_is_stable_and_order_free():
    assert fingerprint({"a": 1, "b": (2, 3)}) == fingerprint({"b": [2, 3], "a": 1})
    assert fingerprint({"a": 1}) != fingerprint({"a": 2}) and len(fingerprint({})) == 16


def test_a_folder_of_another_fingerprint_is_refused(tmp_path):
    claim_folder(tmp_path / "d", "abc", ("images", "labels"))
    assert (tmp_path / "d" / "images").is_dir() and json.loads((tmp_path / "d" / "fingerprint.json").read_text()) == \
        {"fingerprint": "abc"}
    claim_folder(tmp_path / "d", "abc", ("images",))  # the same run resumes
    with pytest.raises(DatasetError, match="holds grasp attempts of another configuration"):
        claim_folder(tmp_path / "d", "xyz", (), what="grasp attempts")


def test_cell_record_is_the_stagers_identity_else_the_description():
    cfg = SimCellConfig(parts=("cube",), n_parts=2)
    wc = sim_workcell(cfg)
    assert cell_record(wc) == cfg.to_dict()
    wc.stager.new_bin(5, 3, "weak")  # a new bin does not change what the scenes are built from
    assert cell_record(wc) == cfg.to_dict()
    assert cell_record(Workcell(wc.cell)) == wc.cell.describe().identity()


def test_plain_data_and_checks():
    K = CameraIntrinsics(64, 48, 50.0, 51.0, 31.5, 23.5, (0.1, 0.0, 0.0, 0.0, 0.0))
    assert intrinsics_dict(K) == {"width": 64, "height": 48, "fx": 50.0, "fy": 51.0, "cx": 31.5, "cy": 23.5,
                                  "dist": [0.1, 0.0, 0.0, 0.0, 0.0]}
    assert rounded(np.array([1 / 3, 2.0]), 3) == [0.333, 2.0]
    with pytest.raises(ConfigError, match=r"n_parts must be \(low, high\)"):
        check_range("n_parts", (5, 2), 1, 60)
    with pytest.raises(ConfigError, match="at least one light"):
        check_lights(())
    check_lights(("dim",))  # names are checked against a stager's presets only
    with pytest.raises(UnknownNameError, match="valid light presets: strong, weak"):
        check_lights(("dim",), ("strong", "weak"))
