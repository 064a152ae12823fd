"""The grasp collection's config: its checks name the field to fix."""

import pytest

from binpick.collect.grasp_config import CAMERA, GraspAttemptConfig
from binpick.errors import ConfigError


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="n_parts"):
        GraspAttemptConfig(n_parts=(5, 2))
    with pytest.raises(ConfigError, match="patch_px"):
        GraspAttemptConfig(patch_px=4)
    with pytest.raises(ConfigError, match="min_visible_fraction"):
        GraspAttemptConfig(min_visible_fraction=0.0)
    with pytest.raises(ConfigError, match="lights"):
        GraspAttemptConfig(lights=())
    assert CAMERA == "overhead"
