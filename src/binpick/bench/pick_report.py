"""The oracle's picking runs (``binpick sim pick``): per-attempt records and the summary over episodes."""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass, field

from binpick.pipeline.record import reason_kind


@dataclass(frozen=True)
class OracleAttempt:
    """One pick of the ground-truth oracle (a recipe's records are binpick.pipeline.record.AttemptRecord)."""

    attempt: int
    part_id: int | None
    part_name: str
    success: bool
    reason: str  # "picked" or why it failed
    tilt_deg: float
    sim_s: float
    wall_s: float


@dataclass(frozen=True)
class PickRunReport:
    attempts: int
    picked: int
    success_rate: float | None  # picked / attempts (None without attempts)
    remaining: int  # parts still in the bin at the end
    unreachable: int  # of those, parts no reachable grasp was found for
    lost: int  # parts that fell out of the bin
    in_tray: int  # parts delivered (can exceed picked: a part dragged along or dropped into the tray)
    sim_s_per_pick: float
    wall_s_per_pick: float
    failure_reasons: dict[str, int]
    skipped: dict[int, str]  # part id → reason it was given up
    leftover: dict[int, str] = field(default_factory=dict)  # part id → why it is still in the bin
    nudges: int = 0  # presses on blocking parts
    records: tuple[OracleAttempt, ...] = field(default=())
    workspace_violations: int = 0
    refused_moves: int = 0

    @classmethod
    def from_records(cls, records: list[OracleAttempt], remaining: int, unreachable: int,
                     skipped: dict[int, str], lost: int, in_tray: int,
                     leftover: dict[int, str] | None = None, nudges: int = 0) -> PickRunReport:
        picked = sum(r.success for r in records)
        per = max(picked, 1)
        return cls(
            attempts=len(records),
            picked=picked,
            success_rate=picked / len(records) if records else None,
            remaining=remaining,
            unreachable=unreachable,
            lost=lost,
            in_tray=in_tray,
            sim_s_per_pick=sum(r.sim_s for r in records) / per,
            wall_s_per_pick=sum(r.wall_s for r in records) / per,
            failure_reasons=dict(Counter(reason_kind(r.reason) for r in records if not r.success)),
            skipped=dict(skipped),
            leftover=dict(leftover or {}),
            nudges=nudges,
            records=tuple(records),
        )

    def with_cell_counters(self, workspace_violations: int, refused_moves: int) -> PickRunReport:
        return dataclasses.replace(self, workspace_violations=workspace_violations, refused_moves=refused_moves)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["skipped"] = {str(k): v for k, v in self.skipped.items()}
        d["leftover"] = {str(k): v for k, v in self.leftover.items()}
        d["leftover_reasons"] = dict(Counter(reason_kind(v) for v in self.leftover.values()))
        return d


def combine_reports(reports: list[PickRunReport]) -> dict:
    """Totals over several episodes (seeds)."""
    attempts = sum(r.attempts for r in reports)
    picked = sum(r.picked for r in reports)
    reasons: Counter[str] = Counter()
    leftover: Counter[str] = Counter()
    for r in reports:
        reasons.update(r.failure_reasons)
        leftover.update(reason_kind(v) for v in r.leftover.values())
    per = max(picked, 1)
    return {
        "episodes": len(reports),
        "attempts": attempts,
        "picked": picked,
        "success_rate": picked / attempts if attempts else None,
        "remaining": sum(r.remaining for r in reports),
        "unreachable": sum(r.unreachable for r in reports),
        "lost": sum(r.lost for r in reports),
        "in_tray": sum(r.in_tray for r in reports),
        "nudges": sum(r.nudges for r in reports),
        "workspace_violations": sum(r.workspace_violations for r in reports),
        "refused_moves": sum(r.refused_moves for r in reports),
        "sim_s_per_pick": sum(r.sim_s_per_pick * max(r.picked, 1) for r in reports) / per,
        "wall_s_per_pick": sum(r.wall_s_per_pick * max(r.picked, 1) for r in reports) / per,
        "failure_reasons": dict(reasons),
        "leftover_reasons": dict(leftover),
    }
