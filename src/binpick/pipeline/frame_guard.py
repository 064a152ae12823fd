"""A cell whose captures are checked before anyone sees them: a frame with a stale band (rows repeated
from the previous capture, :func:`binpick.perception.stale_band.stale_band_rows`) is dropped, logged, and
captured again. Everything else passes through to the wrapped cell."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.cell.interface import Cell, Frame
from binpick.errors import CellError
from binpick.perception.stale_band import stale_band_rows
from binpick.pipeline.record import RunEvent

__all__ = ["FrameGuard"]


class FrameGuard:
    """``cell`` with checked captures (see the module docstring).

    A caller that runs the loop again and again on one cell (a soak, a service) wraps the cell once, so the
    guard remembers the last frames across runs; the loop then tells it where its events go.

    Args:
        cell: the cell to wrap.
        on_event: told of every dropped frame (``RunEvent("stale_frame", …)``); may be replaced.
        retries: captures again at most this often before the capture fails with CellError.
    """

    def __init__(self, cell: Cell, on_event: Callable[[RunEvent], None], retries: int = 2) -> None:
        self._cell = cell
        self.on_event = on_event
        self._retries = max(0, int(retries))
        self._previous: dict[str, np.ndarray] = {}

    def __getattr__(self, name: str):
        if name.startswith("_"):  # not set yet (a copy being made): no recursion through _cell
            raise AttributeError(name)
        return getattr(self._cell, name)

    @property
    def camera_names(self) -> tuple[str, ...]:
        return self._cell.camera_names

    @property
    def workspace(self):
        return self._cell.workspace

    @property
    def tool_kind(self) -> str:
        return self._cell.tool_kind

    def capture(self, camera: str) -> Frame:
        for attempt in range(self._retries + 1):
            frame = self._cell.capture(camera)
            band = stale_band_rows(frame.rgb, self._previous.get(camera))
            self._previous[camera] = frame.rgb
            if band is None:
                return frame
            self.on_event(RunEvent("stale_frame", float(frame.stamp_s),
                                    f"camera {camera}: rows {band[0]}..{band[1]} repeat the previous frame"))
        raise CellError(f"camera {camera} delivered {self._retries + 1} frames in a row with stale rows")
