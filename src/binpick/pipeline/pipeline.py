"""A recipe's pipeline: its stages and the loop's limits, declared as one value."""

from __future__ import annotations

from dataclasses import dataclass, field

from binpick.errors import ConfigError
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.stages import EmptyCheck, Execute, Recover, Refine, Sense

__all__ = ["LoopConfig", "Pipeline"]


@dataclass(frozen=True)
class LoopConfig:
    """The pick loop's limits.

    Attributes:
        max_attempts: stop after this many picks were run (``attempt_limit``).
        max_idle_cycles: stop after this many cycles in a row without a delivered part
            (``nothing_pickable``).
        max_blind_cycles: stop after this many cycles in a row with nothing to try (perception found no
            candidate, or every one lies where a pick failed recently) while the bin does not match its empty
            reference (``nothing_pickable``: something is there, nothing the recipe can try).
        max_rejected_cycles: stop after this many cycles in a row in which every candidate was rejected
            before a pick (``nothing_pickable``); None: only the idle limit applies.
        max_capture_failures: stop after this many captures in a row raised (``capture_failed``).
        looks_per_cycle: after every candidate of a look was rejected, look again, up to this many looks
            per cycle (the avoid list has the rejected spots by then).
        candidates_per_look: try at most this many candidates of one look (None: all of them).
        tries_per_candidate: refine and pick one candidate again after a failed pick, up to this many
            times (seed 001 retries a part three times).
        max_cycles: a hard bound on the run's length.
        avoid: how failed spots are remembered.
        max_recoveries: at most this many recoveries (:class:`~binpick.pipeline.stages.Recover`) per run.
        check_frames: drop frames with a stale band (rows repeated from the previous capture) and capture
            again (:class:`~binpick.pipeline.frame_guard.FrameGuard`).
        stale_frame_retries: captures again at most this often before the capture counts as failed.
    """

    max_attempts: int = 200
    max_idle_cycles: int = 4
    max_blind_cycles: int = 2
    max_rejected_cycles: int | None = None
    max_capture_failures: int = 3
    looks_per_cycle: int = 1
    candidates_per_look: int | None = None
    tries_per_candidate: int = 1
    max_cycles: int = 2000
    avoid: AvoidConfig = field(default_factory=AvoidConfig)
    max_recoveries: int = 8
    check_frames: bool = True
    stale_frame_retries: int = 2

    def __post_init__(self) -> None:
        if self.stale_frame_retries < 0:
            raise ConfigError(f"loop.stale_frame_retries must be >= 0, got {self.stale_frame_retries}")
        if self.max_recoveries < 0:
            raise ConfigError(f"loop.max_recoveries must be >= 0, got {self.max_recoveries}")
        for name in ("max_attempts", "max_idle_cycles", "max_blind_cycles", "max_capture_failures",
                     "looks_per_cycle", "tries_per_candidate", "max_cycles"):
            if getattr(self, name) < 1:
                raise ConfigError(f"loop.{name} must be >= 1, got {getattr(self, name)}")
        if self.max_rejected_cycles is not None and self.max_rejected_cycles < 1:
            raise ConfigError(f"loop.max_rejected_cycles must be >= 1 or None, got {self.max_rejected_cycles}")
        if self.candidates_per_look is not None and self.candidates_per_look < 1:
            raise ConfigError(f"loop.candidates_per_look must be >= 1 or None, got {self.candidates_per_look}")


@dataclass(frozen=True, eq=False)
class Pipeline:
    """One recipe as stages.

    Attributes:
        name: the recipe's name (records and reports).
        sense: looks and perceives the cycle's candidates.
        refine: applied in order to a candidate before its pick.
        execute: plans and runs the pick.
        empty: decides whether the bin is empty when a cycle found nothing to pick (None: no reference;
            the loop then stops on its blind-cycle limit and says so).
        loop: the loop's limits.
        recover: what to do when nothing could be picked and the bin is not empty (None: nothing).
    """

    name: str
    sense: Sense
    execute: Execute
    refine: tuple[Refine, ...] = ()
    empty: EmptyCheck | None = None
    loop: LoopConfig = field(default_factory=LoopConfig)
    recover: Recover | None = None

    @property
    def stages(self) -> tuple[object, ...]:
        return (self.sense, *self.refine, self.execute)

    def stage_names(self) -> dict[str, object]:
        return {"sense": self.sense.name, "refine": [r.name for r in self.refine], "execute": self.execute.name}

    def begin_cycle(self) -> None:
        """Tell every stage with per-cycle state (a ``begin_cycle`` method) that a cycle starts."""
        for s in self.stages:
            hook = getattr(s, "begin_cycle", None)
            if callable(hook):
                hook()
