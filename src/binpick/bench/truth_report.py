"""What a recipe's run left behind, from the simulator's ground truth (scoring after the fact only)."""

from __future__ import annotations

from collections import Counter

from binpick.bench.oracle import OracleConfig, leftover_reasons, select_oracle_grasp
from binpick.cell.sim.cell import SimCell
from binpick.pipeline.record import PipelineRun, reason_kind

__all__ = ["bin_empty", "truth_outcome", "oracle_can_pick"]


def bin_empty(cell: SimCell) -> bool:
    return not any(p.status == "in_bin" for p in cell.part_states())


def oracle_can_pick(cell: SimCell, cfg: OracleConfig | None = None) -> bool:
    """Whether the oracle would find a clear, reachable suction site among the parts in the bin now."""
    if bin_empty(cell):
        return False
    return select_oracle_grasp(cell, cell, cfg or OracleConfig(), set()) is not None


def truth_outcome(cell: SimCell, run: PipelineRun) -> dict:
    """Where the parts are after ``run``: ``remaining`` (in the bin), ``in_tray``, ``lost`` (fell out), each
    part left with what stopped the recipe and what the oracle says of it, whether the oracle could still
    pick one, and the cell's safety counters."""
    states = cell.part_states()
    remaining = [p.id for p in states if p.status == "in_bin"]
    oracle_view = leftover_reasons(cell, cell, OracleConfig(), {}) if remaining else {}
    leftover = {pid: f"{run.stop_reason}: recipe stopped; oracle: {oracle_view.get(pid, '?')}" for pid in remaining}
    return {"parts": len(states), "remaining": len(remaining), "in_tray": sum(p.status == "in_tray" for p in states),
            "lost": sum(p.status == "lost" for p in states), "leftover": {str(k): v for k, v in leftover.items()},
            "leftover_reasons": dict(Counter(reason_kind(v.split("oracle: ", 1)[-1]) for v in leftover.values())),
            "pickable_left": oracle_can_pick(cell), **cell.safety_counters()}
