"""The stage protocols a recipe is made of, and the values that pass between them.

A recipe is a :class:`~binpick.pipeline.recipe.Pipeline`: one *sense* stage (look with the cameras,
perceive candidates), zero or more *refine* stages (each turns a candidate into a better one or rejects
it; it may move the robot, as a stereo servo or a camera alignment does), and one *execute* stage (plans
and runs the pick through the shared suction or jaw executor). The pick loop
(:func:`binpick.pipeline.loop.run_pipeline`) calls them; stages never decide when the run stops.

Stages read the cell only through :class:`~binpick.cell.interface.Cell`; nothing here knows a simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from binpick.cell.interface import Cell, Frame
from binpick.collect.workcell import Workcell
from binpick.control.suction_pick import PickOutcome
from binpick.pipeline.avoid import AvoidList
from binpick.pipeline.candidate import Candidate

__all__ = ["StageContext", "Perception", "Rejection", "Look", "Perceive", "Sense", "Refine", "Execute", "Recover",
           "EmptyCheck", "Onboard", "PickOutcome"]

Scalar = float | int | bool | str | None


class StageContext:
    """What the stages of one run share: the cell (None when perception runs on files), the loop's avoid
    list, the cycle number, and the metrics being recorded, per stage.

    Metrics written while the sense stage runs belong to the cycle (every record of the cycle carries
    them, summed over the cycle's looks where :meth:`add` is used); metrics written by refine and execute
    stages belong to the candidate being tried.
    """

    def __init__(self, cell: Cell | None, avoid: AvoidList) -> None:
        self.cell = cell
        self.avoid = avoid
        self.cycle = 0
        self.metrics: dict[str, dict[str, Scalar]] = {}
        self.cycle_metrics: dict[str, dict[str, Scalar]] = {}
        self._scope = self.metrics

    def sensing(self, on: bool) -> None:
        """The loop says whether the sense stage is running (metrics go to the cycle) or not."""
        self._scope = self.cycle_metrics if on else self.metrics

    def need_cell(self, stage: str) -> Cell:
        if self.cell is None:
            from binpick.errors import ConfigError

            raise ConfigError(f"stage {stage!r} drives the robot and cannot run on image files alone")
        return self.cell

    def metric(self, stage: str, **values: Scalar) -> None:
        """Record measurements of ``stage`` (a later value replaces an earlier one)."""
        self._scope.setdefault(stage, {}).update(values)

    def add(self, stage: str, key: str, value: int | float) -> None:
        """Add ``value`` to a counter of ``stage``."""
        m = self._scope.setdefault(stage, {})
        m[key] = (m.get(key) or 0) + value  # type: ignore[operator]

    def begin_cycle(self, cycle: int) -> None:
        self.cycle = cycle
        self.cycle_metrics.clear()
        self.metrics.clear()

    def take_metrics(self) -> dict[str, dict[str, Scalar]]:
        """The cycle's metrics plus the candidate's recorded since the last call (which start afresh)."""
        out = {k: dict(v) for k, v in self.cycle_metrics.items()}
        for k, v in self.metrics.items():
            out.setdefault(k, {}).update(v)
        self.metrics.clear()
        return out


@dataclass(frozen=True, eq=False)
class Perception:
    """What a sense stage saw: the frames and the candidates in the order to try them (may be lazy:
    an expensive perception can yield one instance's candidates at a time)."""

    frames: tuple[Frame, ...]
    candidates: Iterable[Candidate]


@dataclass(frozen=True, eq=False)
class Rejection:
    """A refine or execute stage's no: ``reason`` is ``"kind: detail"``; ``candidate`` its latest state
    (e.g. re-estimated before it was lost); ``avoid_at`` where to remember the failure (None: the
    candidate's point); ``remember`` False keeps it out of the avoid list whatever its reason; ``retry``
    False: trying the candidate again cannot help (the loop's further tries are skipped)."""

    stage: str
    reason: str
    candidate: Candidate
    avoid_at: np.ndarray | None = None
    remember: bool = True
    retry: bool = True

    @property
    def spot_base_m(self) -> np.ndarray:
        return self.candidate.point_base_m if self.avoid_at is None else np.asarray(self.avoid_at, float)


@runtime_checkable
class Look(Protocol):
    """Drives the cameras (and the arm, for a camera on the tool) to take a cycle's frames."""

    def look(self, ctx: StageContext) -> tuple[Frame, ...]: ...


@runtime_checkable
class Perceive(Protocol):
    """Frames → candidates: pure perception, also runnable on image files (``ctx.cell`` None)."""

    name: str

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> Iterable[Candidate]: ...


@runtime_checkable
class Sense(Protocol):
    """A cycle's perception: look, then perceive (:class:`~binpick.pipeline.sense.LookThenPerceive`), or
    look again until what was perceived holds still (:class:`~binpick.pipeline.sense.UntilStill`)."""

    name: str

    def sense(self, ctx: StageContext) -> Perception: ...


@runtime_checkable
class Refine(Protocol):
    """A candidate → a better candidate, or a :class:`Rejection`. May move the robot."""

    name: str

    def refine(self, candidate: Candidate, ctx: StageContext) -> Candidate | Rejection: ...


@runtime_checkable
class Execute(Protocol):
    """Plans a pick of a candidate (None: no reachable, collision-free plan) and runs it."""

    name: str

    def plan(self, candidate: Candidate, ctx: StageContext) -> object | None: ...

    def execute(self, candidate: Candidate, plan: object, ctx: StageContext) -> PickOutcome: ...


@runtime_checkable
class EmptyCheck(Protocol):
    """Whether the bin matches its empty reference (:class:`~binpick.pipeline.empty_check.EmptyBinCheck`):
    ``(empty, one line saying what was compared)``. May move the arm out of a camera's view."""

    def is_empty(self, ctx: StageContext) -> tuple[bool, str]: ...


@runtime_checkable
class Recover(Protocol):
    """What the loop does when a look found nothing it could pick but the bin is not empty (a part standing
    on its edge, leaning on a wall): e.g. press the highest thing over. ``recover`` returns one line saying
    what it did, or None when it found nothing to do. Bounded by :attr:`LoopConfig.max_recoveries`."""

    name: str

    def recover(self, frames: Sequence[Frame], ctx: StageContext) -> str | None: ...


@runtime_checkable
class Onboard(Protocol):
    """A cell (its description keys the cache; its stager, labels and photographer collect the data) and
    the parts → the recipe's artefacts, from the cache or made now (:mod:`binpick.pipeline.cache`)."""

    def __call__(self, work: Workcell, cfg: object, parts: tuple[str, ...], say: Callable[[str], None]) -> object: ...
