"""Recipe two-level: how the segmenter's operating cut and the first level's plane are read from its files."""

import json

import pytest

from binpick.errors import ConfigError
from binpick.recipes.two_level import operating_threshold, part_height


def test_operating_cut_from_validation_then_from_the_loss_alpha(tmp_path):
    assert operating_threshold(tmp_path) is None
    (tmp_path / "train_config.json").write_text(json.dumps({"extras": {"alpha": 0.97}}))
    assert operating_threshold(tmp_path) == 0.97  # a model trained before the cut was chosen on validation
    (tmp_path / "metrics.json").write_text(json.dumps({"best": {"val_threshold": 0.9}}))
    assert operating_threshold(tmp_path) == 0.9


def test_the_working_plane_comes_from_the_photo_manifest(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"bin_floor_z_m": 0.01, "part_height_m": {"a": 0.035,
                                                                                                 "b": 0.02}}))
    assert part_height(tmp_path) == (0.01, 0.035)
    (tmp_path / "manifest.json").write_text("{}")
    with pytest.raises(ConfigError, match="plane_z_m"):
        part_height(tmp_path)
