"""The oracle policy: picks with ground-truth poses. It proves the cell and bounds every recipe.

Selection: among suction sites that are clear (nothing above the cup's
footprint, flat under it) and tilted less than ``max_tilt_deg``, the highest
one whose stand-off and grasp poses are reachable without collision. A part
that fails ``max_failures_per_part`` times is skipped with its reason.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field

from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.pick_report import AttemptRecord, PickRunReport
from binpick.control.suction_pick import SuctionPickConfig, execute_suction_pick, plan_suction_pick


@dataclass(frozen=True)
class OracleConfig:
    max_tilt_deg: float = 40.0
    max_failures_per_part: int = 2
    max_attempts: int = 200
    max_candidates_planned: int = 12  # per cycle, highest first
    pick: SuctionPickConfig = field(default_factory=SuctionPickConfig)


def select_oracle_grasp(cell: Cell, truth: GroundTruthSource, cfg: OracleConfig, skip: set[int]):
    """The highest clear, reachable suction site of an unoccluded part: (candidate, plan) or None.

    Parts with something lying on them come last (lifting one would drag its
    neighbour along), the least covered first.
    """
    max_tilt = math.radians(cfg.max_tilt_deg)
    cands = [c for c in truth.grasp_candidates() if c.clear and c.tilt_rad <= max_tilt and c.part_id not in skip]
    covered = truth.covered_fractions()
    cands.sort(key=lambda c: (round(covered.get(c.part_id, 0.0), 2), -c.point_world[2]))
    for c in cands[: cfg.max_candidates_planned]:
        plan = plan_suction_pick(cell, c.point_world, c.normal_world, cfg.pick)
        if plan is not None:
            return c, plan
    return None


def run_oracle(cell: Cell, truth: GroundTruthSource, cfg: OracleConfig, progress=None) -> PickRunReport:
    """Pick until the bin is empty, nothing reachable is left, or the attempt budget is spent."""
    failures: Counter[int] = Counter()
    records: list[AttemptRecord] = []
    skipped: dict[int, str] = {}
    cell.home()
    while len(records) < cfg.max_attempts:
        in_bin = {p.id for p in truth.part_states() if p.status == "in_bin"}
        if not in_bin:
            break
        wall0, sim0 = time.perf_counter(), cell.time_s()
        chosen = select_oracle_grasp(cell, truth, cfg, set(skipped))
        if chosen is None:
            break
        cand, plan = chosen
        outcome = execute_suction_pick(cell, plan, cfg.pick)
        records.append(
            AttemptRecord(
                attempt=len(records) + 1,
                part_id=cand.part_id,
                success=outcome.success,
                reason=outcome.reason,
                tilt_deg=math.degrees(cand.tilt_rad),
                sim_s=cell.time_s() - sim0,
                wall_s=time.perf_counter() - wall0,
            )
        )
        if not outcome.success:
            failures[cand.part_id] += 1
            if failures[cand.part_id] >= cfg.max_failures_per_part:
                skipped[cand.part_id] = outcome.reason
        if progress:
            progress(records[-1])
    cell.home()
    states = truth.part_states()
    remaining = [p.id for p in states if p.status == "in_bin"]
    return PickRunReport.from_records(
        records,
        remaining=len(remaining),
        unreachable=len([p for p in remaining if p not in skipped]),
        skipped=skipped,
        lost=len([p for p in states if p.status == "lost"]),
    )
