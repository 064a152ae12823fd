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

import numpy as np

from binpick.bench.pick_report import OracleAttempt, PickRunReport
from binpick.cell.interface import Cell
from binpick.cell.truth import GroundTruthSource
from binpick.control.nudge import NudgeConfig, execute_nudge, press_point
from binpick.control.suction_pick import (
    SuctionPickConfig,
    execute_suction_pick,
    plan_suction_pick,
)


@dataclass(frozen=True)
class OracleConfig:
    max_tilt_deg: float = 40.0
    max_failures_per_part: int = 2
    max_attempts: int = 200
    max_candidates_planned: int = 12  # per cycle, highest first
    max_nudges: int = 8  # presses on blocking parts when nothing is pickable (0 = never)
    pick: SuctionPickConfig = field(default_factory=SuctionPickConfig)
    nudge: NudgeConfig = field(default_factory=NudgeConfig)


def select_oracle_grasp(cell: Cell, truth: GroundTruthSource, cfg: OracleConfig, skip: set[int]):
    """The highest clear, reachable suction site of an unoccluded part: (candidate, plan) or None.

    Parts with something lying on them come last (lifting one would drag its
    neighbour along), the least covered first.
    """
    max_tilt = math.radians(cfg.max_tilt_deg)
    cands = [c for c in truth.grasp_candidates() if c.clear and c.tilt_rad <= max_tilt and c.part_id not in skip]
    if not cands:
        return None
    covered = truth.covered_fractions()  # renders every part: only when there is something to rank
    cands.sort(key=lambda c: (round(covered.get(c.part_id, 0.0), 2), -c.point_world[2]))
    for c in cands[: cfg.max_candidates_planned]:
        plan = plan_suction_pick(cell, c.point_world, c.normal_world, cfg.pick)
        if plan is not None:
            return c, plan
    return None


def run_oracle(cell: Cell, truth: GroundTruthSource, cfg: OracleConfig, progress=None) -> PickRunReport:
    """Pick until the bin is empty, nothing reachable is left, or the attempt budget is spent."""
    failures: Counter[int] = Counter()
    records: list[OracleAttempt] = []
    skipped: dict[int, str] = {}
    nudges = 0
    names = {p.id: p.name for p in truth.part_states()}
    cell.home()
    while len(records) < cfg.max_attempts:
        in_bin = {p.id for p in truth.part_states() if p.status == "in_bin"}
        if not in_bin:
            break
        wall0, sim0 = time.perf_counter(), cell.time_s()
        wait_until_still(cell, truth)
        chosen = select_oracle_grasp(cell, truth, cfg, set(skipped))
        if chosen is None:
            if nudges < cfg.max_nudges and _nudge_blocker(cell, truth, cfg, skipped):
                nudges += 1
                continue
            break
        cand, plan = chosen
        outcome = execute_suction_pick(cell, plan, cfg.pick)
        records.append(
            OracleAttempt(
                attempt=len(records) + 1,
                part_id=cand.part_id,
                part_name=names.get(cand.part_id, "?"),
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
        in_tray=len([p for p in states if p.status == "in_tray"]),
        leftover=leftover_reasons(cell, truth, cfg, skipped),
        nudges=nudges,
    )


def _nudge_blocker(cell: Cell, truth: GroundTruthSource, cfg: OracleConfig, skipped: dict[int, str]) -> bool:
    """Press over the highest part that blocks the bin (tilted first); True if a press was made."""
    reasons = {pid: why for pid, why in leftover_reasons(cell, truth, cfg, skipped).items()
               if not why.startswith("no_suction_site")}  # pressing cannot give a part a flat face
    heights = {p.id: p.T_world_part[2, 3] for p in truth.part_states() if p.id in reasons}
    order = sorted(reasons, key=lambda pid: (not reasons[pid].startswith("tilted"), -heights[pid]))
    for pid in order:
        point = press_point(cell, truth.part_surface_points(pid), cfg.nudge)
        if point is not None and execute_nudge(cell, point, cfg.nudge):
            for p in [p for p, why in skipped.items() if not why.startswith("no_")]:
                skipped.pop(p)  # the bin changed: give skipped parts another chance
            return True
    return False


def wait_until_still(cell: Cell, truth: GroundTruthSource, tol_m: float = 0.001, period_s: float = 0.1,
                     max_s: float = 2.0) -> None:
    """Let the bin come to rest: plan only on parts that moved less than ``tol_m`` in ``period_s``."""
    before = {p.id: p.T_world_part[:3, 3] for p in truth.part_states() if p.status == "in_bin"}
    for _ in range(int(max_s / period_s)):
        cell.wait(period_s)
        now = {p.id: p.T_world_part[:3, 3] for p in truth.part_states() if p.status == "in_bin"}
        if all(np.linalg.norm(now[i] - before[i]) < tol_m for i in now if i in before):
            return
        before = now


def leftover_reasons(cell: Cell, truth: GroundTruthSource, cfg: OracleConfig, skipped: dict[int, str]) -> dict[int, str]:
    """Why each part still in the bin was not picked, so nothing is left unexplained."""
    max_tilt = math.radians(cfg.max_tilt_deg)
    in_bin = [p.id for p in truth.part_states() if p.status == "in_bin"]
    cands = truth.grasp_candidates()
    out: dict[int, str] = {}
    for pid in in_bin:
        mine = [c for c in cands if c.part_id == pid]
        upright = [c for c in mine if c.tilt_rad <= max_tilt]
        if pid in skipped:
            out[pid] = f"gave up after {cfg.max_failures_per_part} failures: {skipped[pid]}"
        elif not mine:
            out[pid] = "no_suction_site: no flat face of the part fits the cup"
        elif not upright:
            out[pid] = f"tilted: every suction site is tilted more than {cfg.max_tilt_deg:.0f} deg"
        elif any(c.obstruction == "covered" for c in upright):
            out[pid] = "covered: its upright suction sites lie under other parts"
        elif not any(c.clear for c in upright):
            out[pid] = "not_flat: no upright suction site is flat and whole under the cup"
        else:
            out[pid] = "no_reachable_pose: no collision-free stand-off and grasp pose"
    return out
