"""What the service tests share: a vision service without a cell (uploads only, no simulator)."""

import pytest

from binpick.recipes.binpick import BinpickConfig, depth_suction_stage
from binpick.service.vision import VisionService


@pytest.fixture
def upload_service() -> VisionService:
    return VisionService("binpick", depth_suction_stage(None, None, BinpickConfig()))
