"""The frame guard drops a frame with a stale band, logs it and captures again; it gives up with
CellError after its retries; everything else passes through to the cell."""

import numpy as np
import pytest

from binpick.cell.interface import Frame
from binpick.errors import CellError
from binpick.geometry.camera import CameraIntrinsics
from binpick.pipeline.frame_guard import FrameGuard

INTR = CameraIntrinsics(48, 32, 40.0, 40.0, 24.0, 16.0)


class NoisyCamera:
    """A camera whose frames have sensor noise; ``stale`` lists the captures that repeat rows 8..20."""

    camera_names = ("overhead",)
    tool_kind = "suction"

    def __init__(self, stale=()):
        self.rng = np.random.default_rng(0)
        self.stale, self.n, self.last, self.t = set(stale), 0, None, 0.0

    def capture(self, camera):
        rgb = np.clip(120 + self.rng.normal(0, 3, (32, 48, 3)), 0, 255).astype(np.uint8)
        if self.n in self.stale and self.last is not None:
            rgb[8:20] = self.last[8:20]
        self.n += 1
        self.t += 0.1
        self.last = rgb
        return Frame(camera, rgb, None, INTR, np.eye(4), self.t)

    def time_s(self):
        return self.t


def test_a_stale_frame_is_dropped_and_captured_again():
    events = []
    guard = FrameGuard(NoisyCamera(stale={2}), events.append)
    for _ in range(3):
        f = guard.capture("overhead")
    assert len(events) == 1 and events[0].kind == "stale_frame" and "rows 8..20" in events[0].detail
    assert f.stamp_s == pytest.approx(0.4)  # the fourth capture, the stale third one dropped
    assert guard.time_s() == pytest.approx(0.4) and guard.camera_names == ("overhead",)


def test_the_guard_gives_up_after_its_retries():
    events = []
    guard = FrameGuard(NoisyCamera(stale={1, 2, 3}), events.append, retries=2)
    guard.capture("overhead")
    with pytest.raises(CellError, match="3 frames in a row with stale rows"):
        guard.capture("overhead")
    assert len(events) == 3
