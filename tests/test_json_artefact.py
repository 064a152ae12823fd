"""A JSON artefact that names its format: read back, or one error that names the problem and the fix."""

import json

import pytest

from binpick.errors import DatasetError
from binpick.json_artefact import read_json_artefact


def _read(path):
    return read_json_artefact(path, "thing/1", "binpick thing", "make one first", "make it again")


def test_reads_its_own_format_and_names_each_fault(tmp_path):
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"format": "thing/1", "x": 2}))
    assert _read(good) == {"format": "thing/1", "x": 2}
    with pytest.raises(DatasetError, match="does not exist: make one first"):
        _read(tmp_path / "none.json")
    (tmp_path / "torn.json").write_text('{"format": "thi')
    with pytest.raises(DatasetError, match="unreadable: make it again"):
        _read(tmp_path / "torn.json")
    for other in ([1, 2], {"format": "thing/2"}, {"x": 1}):
        (tmp_path / "other.json").write_text(json.dumps(other))
        with pytest.raises(DatasetError, match=r"not a binpick thing \(thing/1\): make it again"):
            _read(tmp_path / "other.json")
