"""What every recipe's run ends with: the report of its attempts and why any part was left."""

from __future__ import annotations

from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.oracle import OracleConfig, leftover_reasons
from binpick.control.pick_report import AttemptRecord, PickRunReport

__all__ = ["bin_empty", "finish_report"]


def bin_empty(truth: GroundTruthSource) -> bool:
    return not any(p.status == "in_bin" for p in truth.part_states())


def finish_report(cell: Cell, truth: GroundTruthSource, records: list[AttemptRecord], stop: str) -> PickRunReport:
    """The run's :class:`PickRunReport`; each part left says what stopped the recipe (``stop``) and
    what the oracle would say of the part."""
    states = truth.part_states()
    remaining = [p.id for p in states if p.status == "in_bin"]
    oracle_view = leftover_reasons(cell, truth, OracleConfig(), {})
    leftover = {pid: f"{stop.split(':')[0]}: recipe stopped; oracle: {oracle_view.get(pid, '?')}" for pid in remaining}
    return PickRunReport.from_records(
        records, remaining=len(remaining), unreachable=len(remaining), skipped={},
        lost=len([p for p in states if p.status == "lost"]),
        in_tray=len([p for p in states if p.status == "in_tray"]),
        leftover=leftover)
