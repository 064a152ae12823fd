"""Looking: take a cycle's frames, and look again until what was perceived holds still."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Frame
from binpick.errors import ConfigError
from binpick.perception.motionless import is_motionless
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Perceive, Perception, StageContext

__all__ = ["CameraLook", "LookThenPerceive", "StillConfig", "until_still"]


@dataclass(frozen=True)
class CameraLook:
    """Capture ``cameras`` in turn; with ``home``, the arm goes home first (out of a fixed camera's view),
    unless the tool is within ``clear_tol_m`` of one of ``clear_positions_m`` (base frame, metres: where
    the arm was measured to hide nothing, :func:`binpick.collect.clear_view.clear_of_view`)."""

    cameras: tuple[str, ...]
    home: bool = True
    clear_positions_m: tuple[tuple[float, float, float], ...] = ()
    clear_tol_m: float = 0.02

    def look(self, ctx: StageContext) -> tuple[Frame, ...]:
        cell = ctx.need_cell("look")
        if self.home and not self._clear(cell.tool_pose()[:3, 3]):
            cell.home()
        return tuple(cell.capture(c) for c in self.cameras)

    def _clear(self, tool_m: np.ndarray) -> bool:
        return any(float(np.linalg.norm(tool_m - np.asarray(p))) <= self.clear_tol_m for p in self.clear_positions_m)


@dataclass(frozen=True, eq=False)
class LookThenPerceive:
    """The plain sense stage: one look, then perception on its frames (timed as ``seconds``)."""

    look_stage: CameraLook
    perceive_stage: Perceive

    @property
    def name(self) -> str:
        return self.perceive_stage.name

    def sense(self, ctx: StageContext) -> Perception:
        frames = self.look_stage.look(ctx)
        t0 = time.perf_counter()
        candidates = self.perceive_stage.perceive(frames, ctx)  # may be lazy: the loop draws what it tries
        ctx.add(self.name, "seconds", time.perf_counter() - t0)
        return Perception(frames, candidates)


@dataclass(frozen=True)
class StillConfig:
    """Seed 000 §3: a part is motionless once it moved less than ``tol_m`` over ``window_s``; captures
    ``period_s`` apart, for at most ``timeout_s`` (seconds, metres)."""

    window_s: float = 1.0
    tol_m: float = 0.012
    period_s: float = 0.25
    timeout_s: float = 5.0

    def __post_init__(self) -> None:
        if not (self.window_s >= 0 and self.tol_m > 0 and self.period_s > 0 and self.timeout_s >= 0):
            raise ConfigError(f"still: window_s and timeout_s must be >= 0, tol_m and period_s > 0; got {self}")


def until_still(ctx: StageContext, look: CameraLook, perceive_one: Callable[[Sequence[Frame]], Candidate | None],
                cfg: StillConfig) -> tuple[tuple[Frame, ...], Candidate | None]:
    """Look and perceive until the candidate found has held still for ``cfg.window_s``.

    The first look uses ``look`` as configured (e.g. homing the arm), the repeats the same cameras
    without moving. Returns the last frames and the still candidate, or ``None`` when none held still
    before ``cfg.timeout_s`` of cell time.
    """
    cell = ctx.need_cell("until_still")
    again = dataclasses.replace(look, home=False)
    track: list[tuple[float, np.ndarray]] = []
    frames = look.look(ctx)
    t_end = cell.time_s() + cfg.timeout_s
    while True:
        found = perceive_one(frames)
        if found is not None:
            track.append((frames[0].stamp_s, found.point_base_m[:2]))
            if is_motionless(track, cfg.window_s, cfg.tol_m):
                return frames, found
        cell.wait(cfg.period_s)
        if cell.time_s() > t_end:
            return frames, None
        frames = again.look(ctx)
