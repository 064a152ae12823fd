"""The pose captures' config: its checks name the field to fix."""

import pytest

from binpick.collect.pose_config import CAMERA, PoseCaptureConfig
from binpick.errors import ConfigError, UnknownNameError


def test_config_errors_name_the_fix():
    with pytest.raises(ConfigError, match="detector"):
        PoseCaptureConfig(box_source="hog")
    with pytest.raises(UnknownNameError, match="box source"):
        PoseCaptureConfig(box_source="yolo")
    with pytest.raises(ConfigError, match="lights"):
        PoseCaptureConfig(lights=())
    with pytest.raises(ConfigError, match="neighbours"):
        PoseCaptureConfig(neighbours=(3, 1))
    with pytest.raises(ConfigError, match="n_samples"):
        PoseCaptureConfig(n_samples=0)
    assert CAMERA == "wrist_center" and PoseCaptureConfig().patch_px == 64
