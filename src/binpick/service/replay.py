"""``binpick replay``: perception re-run on recorded cycles, for regression testing.

Each snapshot's frame goes through the recipe's perception again (no avoid list, as the service's first
look of a spot); the candidates, rounded as the records round them, are compared with the recorded ones in
perception's order. A cycle whose candidates differ in any field is ``changed``.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from binpick.cell.description import CellDescription, description_to_dict
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.stages import Perceive, StageContext
from binpick.recipes.detect_files import candidate_record
from binpick.service.snapshots import read_snapshot

__all__ = ["replay_snapshots"]


def _first_difference(a: list[dict], b: list[dict]) -> str:
    if len(a) != len(b):
        return f"{len(b)} candidates recorded, {len(a)} now"
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        for k in sorted(set(x) | set(y)):
            if x.get(k) != y.get(k):
                return f"candidate {i}: {k} was {y.get(k)}, now {x.get(k)}"
    return ""


def replay_snapshots(folders: Sequence[Path], perceive_for: Callable[[CellDescription, Sequence[Path]], Perceive],
                     say: Callable[[str], None] = lambda _m: None) -> dict:
    """Re-run perception on each snapshot folder; ``perceive_for(description, folders)`` builds the
    recipe's perception for a cell description (once per distinct description)."""
    snaps = [read_snapshot(f) for f in folders]
    built: dict[str, Perceive] = {}
    cycles, ms = [], []
    for snap in snaps:
        key = json.dumps(description_to_dict(snap.description), sort_keys=True)
        if key not in built:
            built[key] = perceive_for(snap.description, [s.folder for s in snaps])
        perceive = built[key]
        limit = int(snap.look.get("max_candidates") or 10**6)
        t0 = time.perf_counter()
        found = []
        for c in perceive.perceive([snap.frame], StageContext(None, AvoidList(AvoidConfig()))):
            found.append(c)
            if len(found) >= limit:
                break
        took = 1e3 * (time.perf_counter() - t0)
        ms.append(took)
        now = [candidate_record(c, snap.frame, with_base=True) for c in found]
        recorded = snap.look.get("candidates", [])
        diff = _first_difference(now, recorded)
        rec_ms = (snap.look.get("timings_ms") or {}).get("perception")
        cycles.append({"snapshot": str(snap.folder), "look_id": snap.look.get("look_id"), "changed": bool(diff),
                       "difference": diff, "candidates": len(now), "recorded_candidates": len(recorded),
                       "ms": round(took, 2), "recorded_ms": rec_ms})
        say(f"{snap.folder.name}: {'CHANGED: ' + diff if diff else 'same'} ({len(now)} candidates, {took:.0f} ms)")
    changed = sum(c["changed"] for c in cycles)
    return {"cycles": len(cycles), "changed": changed, "unchanged": len(cycles) - changed,
            "all_reproduced": changed == 0 and bool(cycles),
            "ms_median": round(statistics.median(ms), 2) if ms else None, "per_cycle": cycles}
