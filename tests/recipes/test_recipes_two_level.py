"""Recipe two-level: how the segmenter's operating cut and the first level's plane are read from its files."""

import json

import pytest

from binpick.control.two_level import TwoLevelConfig, TwoLevelController
from binpick.errors import ConfigError
from binpick.recipes.two_level import operating_threshold


def test_operating_cut_from_validation_then_from_the_loss_alpha(tmp_path):
    assert operating_threshold(tmp_path) is None
    (tmp_path / "train_config.json").write_text(json.dumps({"extras": {"alpha": 0.97}}))
    assert operating_threshold(tmp_path) == 0.97  # a model trained before the cut was chosen on validation
    (tmp_path / "metrics.json").write_text(json.dumps({"best": {"val_threshold": 0.9}}))
    assert operating_threshold(tmp_path) == 0.9


def test_the_controller_needs_its_working_plane():
    with pytest.raises(ConfigError, match="plane_z_m"):
        TwoLevelController(None, lambda rgb: (0.5, 0.5), lambda rgb: rgb[..., 0], TwoLevelConfig())
