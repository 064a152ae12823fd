"""What a pipeline run records: one entry per candidate the loop committed to, and why the run stopped."""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

__all__ = ["AttemptRecord", "PipelineRun", "RunEvent", "STOP_REASONS", "reason_kind", "flat_metrics"]

STOP_REASONS = ("bin_empty", "nothing_pickable", "capture_failed", "attempt_limit")
StopReason = Literal["bin_empty", "nothing_pickable", "capture_failed", "attempt_limit"]


def reason_kind(reason: str) -> str:
    """``"no_seal"`` of ``"no_seal"``, ``"motion_failed: …"`` → ``"motion_failed"``."""
    return reason.split(":", 1)[0].split(" after ")[0].strip()


@dataclass(frozen=True)
class RunEvent:
    """Something the run detected and handled between picks: ``kind`` (``look``, ``capture_failed``,
    ``stale_frame``, …), the cell time it happened, and a one-line detail."""

    kind: str
    t_s: float
    detail: str = ""


@dataclass(frozen=True)
class AttemptRecord:
    """One candidate the loop tried.

    Attributes:
        index: 1-based over the run's records.
        cycle: the cycle it was tried in.
        executed: a pick was run (the tool went for the part); False: a stage rejected it first.
        attempt: 1-based count of executed picks (None when not executed).
        success: the part was delivered.
        reason: ``"picked"`` or why not (``"kind: detail"``).
        stage: the stage whose outcome this is (the execute stage, or the one that rejected it).
        candidate: the candidate's summary as the last stage left it (:meth:`Candidate.summary`).
        tries: picks run on it (a recipe may try again after a failed pick).
        sim_s, wall_s: cell and wall time since the previous record (or the run's start).
        metrics: per stage, what it measured (e.g. ``{"stereo_servo": {"iterations": 2}}``).
        scores: what observers scored from outside (ground truth in a bench); empty in a real cell.
        t_s: the cell time at the record's end (its start is the previous record's end, or the run's start).
    """

    index: int
    cycle: int
    executed: bool
    attempt: int | None
    success: bool
    reason: str
    stage: str
    candidate: Mapping[str, object]
    tries: int
    sim_s: float
    wall_s: float
    metrics: Mapping[str, Mapping[str, object]] = field(default_factory=dict)
    scores: Mapping[str, object] = field(default_factory=dict)
    t_s: float = 0.0

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def value(self, key: str) -> object:
        """A score or a stage metric by name (scores first; the last stage that measured ``key``)."""
        if key in self.scores:
            return self.scores[key]
        return flat_metrics(self.metrics).get(key)


def flat_metrics(metrics: Mapping[str, Mapping[str, object]]) -> dict[str, object]:
    """Every stage's metrics in one dict (a later stage's value of the same name wins)."""
    out: dict[str, object] = {}
    for m in metrics.values():
        out.update(m)
    return out


@dataclass(frozen=True)
class PipelineRun:
    """A run's records and its end.

    Attributes:
        records: every candidate tried, in order.
        stop_reason: ``bin_empty`` (nothing found and the bin matches its empty reference),
            ``nothing_pickable`` (parts or objects are there but none was picked for the loop's idle limit),
            ``capture_failed`` (the cameras failed the loop's limit of times in a row) or
            ``attempt_limit``.
        stop_detail: one line saying what decided it.
        cycles: cycles run.
        capture_failures: captures that raised.
        sim_s, wall_s: the whole run's cell and wall time.
        recoveries: recoveries run (a press on a part nothing could be picked from).
        events: what the loop detected and handled besides picks (:class:`RunEvent`), in order.
        t0_s: the cell time at the run's start.
    """

    records: tuple[AttemptRecord, ...]
    stop_reason: StopReason
    stop_detail: str
    cycles: int
    capture_failures: int
    sim_s: float
    wall_s: float
    recoveries: int = 0
    events: tuple[RunEvent, ...] = ()
    t0_s: float = 0.0

    @property
    def attempts(self) -> int:
        return sum(r.executed for r in self.records)

    @property
    def picked(self) -> int:
        return sum(r.success for r in self.records)

    @property
    def success_rate(self) -> float | None:
        return self.picked / self.attempts if self.attempts else None

    def failure_reasons(self) -> dict[str, int]:
        """Reason kinds of the failed picks (executed, not delivered)."""
        return dict(Counter(reason_kind(r.reason) for r in self.records if r.executed and not r.success))

    def rejection_reasons(self) -> dict[str, int]:
        """Reason kinds of the candidates rejected before a pick."""
        return dict(Counter(reason_kind(r.reason) for r in self.records if not r.executed))

    def summary(self) -> dict[str, object]:
        per = max(self.picked, 1)
        return {"attempts": self.attempts, "picked": self.picked, "success_rate": self.success_rate,
                "stop_reason": self.stop_reason, "stop_detail": self.stop_detail, "cycles": self.cycles,
                "capture_failures": self.capture_failures, "recoveries": self.recoveries,
                "events": dict(Counter(e.kind for e in self.events)),
                "sim_s": self.sim_s, "wall_s": self.wall_s,
                "sim_s_per_pick": self.sim_s / per, "wall_s_per_pick": self.wall_s / per,
                "failure_reasons": self.failure_reasons(), "rejection_reasons": self.rejection_reasons()}

    def to_dict(self) -> dict:
        return {**self.summary(), "records": [r.to_dict() for r in self.records]}
