"""Observers: how a bench watches a run from outside and scores it (from ground truth) after the fact.

An observer is told what happens; it cannot change what the loop does. What
``on_select`` and ``on_record`` return is merged into the record's ``scores``.
The pick loop and its stages never read ground truth: only observers may.
"""

from __future__ import annotations

from collections.abc import Mapping

from binpick.pipeline.candidate import Candidate
from binpick.pipeline.record import AttemptRecord, PipelineRun
from binpick.pipeline.stages import Perception

__all__ = ["Observer"]


class Observer:
    """Does nothing; subclasses override what they watch."""

    def on_start(self) -> None:
        """The run starts (the arm is about to go home)."""

    def on_cycle(self, cycle: int) -> None:
        """A cycle starts."""

    def on_perceived(self, perception: Perception) -> None:
        """A sense stage has looked (nothing has moved since its frames)."""

    def on_select(self, candidate: Candidate) -> Mapping[str, object] | None:
        """The loop commits to ``candidate``; nothing has moved towards it yet."""
        return None

    def on_record(self, record: AttemptRecord) -> Mapping[str, object] | None:
        """The loop is done with a candidate (picked, failed or rejected)."""
        return None

    def on_stop(self, run: PipelineRun) -> None:
        """The run has ended."""
