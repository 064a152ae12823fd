"""The pick loop with scripted stages in a real (empty) simulated cell: stop reasons, the avoid list,
retries, relooks, records and observers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.control.suction_pick import PickOutcome
from binpick.errors import CellError, ConfigError
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.loop import (
    Streaks,
    ordered_candidates,
    run_pipeline,
    stop_decision,
)
from binpick.pipeline.observer import Observer
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.pipeline.stages import Perception, Rejection, StageContext


@pytest.fixture(scope="module")
def cell():
    return SimCell(SimCellConfig(parts=("cuboid",), n_parts=0))


def _c(x: float, y: float = 0.0, stage: str = "script") -> Candidate:
    return Candidate.suction(np.array([x, y, 0.05]), None, stage)


@dataclass
class ScriptedSense:
    """Cycle k's look returns ``looks[k]`` (the last one forever after); a CellError entry raises."""

    looks: list
    name: str = "scripted_sense"
    calls: int = 0

    def sense(self, ctx: StageContext) -> Perception:
        item = self.looks[min(self.calls, len(self.looks) - 1)]
        self.calls += 1
        if isinstance(item, Exception):
            raise item
        ctx.add(self.name, "looks", 1)
        return Perception((), list(item))


@dataclass
class ScriptedPick:
    """Succeeds at candidates whose x is in ``good``; records what it was asked."""

    good: set = field(default_factory=set)
    name: str = "scripted_pick"
    tried: list = field(default_factory=list)
    unreachable: set = field(default_factory=set)

    def plan(self, candidate, ctx):
        return None if round(float(candidate.point_base_m[0]), 3) in self.unreachable else "plan"

    def execute(self, candidate, plan, ctx) -> PickOutcome:
        x = round(float(candidate.point_base_m[0]), 3)
        self.tried.append(x)
        ctx.metric(self.name, x=x)
        return PickOutcome(x in self.good, "picked" if x in self.good else "no_seal", 0.0)


@dataclass
class Empty:
    answer: bool
    calls: int = 0

    def is_empty(self, ctx):
        self.calls += 1
        return self.answer, f"scripted: {self.answer}"


def _run(cell, sense, pick, empty=None, refine=(), observers=(), **loop):
    avoid = loop.pop("avoid", AvoidConfig())
    return run_pipeline(cell, Pipeline("test", sense, pick, tuple(refine), empty, LoopConfig(avoid=avoid, **loop)),
                        observers)


def test_no_candidate_and_an_empty_reference_match_stop_as_bin_empty(cell):
    pick = ScriptedPick(good={0.4})
    run = _run(cell, ScriptedSense([[_c(0.4)], []]), pick, Empty(True))
    assert run.stop_reason == "bin_empty" and run.picked == 1 and run.cycles == 2
    assert run.records[0].executed and run.records[0].attempt == 1


def test_nothing_recognised_in_a_full_bin_is_nothing_pickable_after_the_blind_limit(cell):
    empty = Empty(False)
    run = _run(cell, ScriptedSense([[]]), ScriptedPick(), empty, max_blind_cycles=3)
    assert run.stop_reason == "nothing_pickable" and run.cycles == 3 and empty.calls == 3
    assert "not empty" in run.stop_detail


def test_without_a_reference_perception_alone_decides_and_says_so(cell):
    run = _run(cell, ScriptedSense([[]]), ScriptedPick(), None, max_blind_cycles=2)
    assert run.stop_reason == "bin_empty" and "perception alone" in run.stop_detail


def test_failed_picks_count_towards_the_idle_limit(cell):
    pick = ScriptedPick()
    run = _run(cell, ScriptedSense([[_c(0.40)], [_c(0.45)], [_c(0.50)]]), pick, Empty(False), max_idle_cycles=3,
               avoid=AvoidConfig(cycles=0))
    assert run.stop_reason == "nothing_pickable" and run.attempts == 3 and run.picked == 0
    assert run.failure_reasons() == {"no_seal": 3}


def test_attempt_limit_and_capture_failures(cell):
    run = _run(cell, ScriptedSense([[_c(0.4)]]), ScriptedPick(good={0.4}), Empty(False), max_attempts=2)
    assert run.stop_reason == "attempt_limit" and run.attempts == 2
    sense = ScriptedSense([CellError("camera timed out")])
    run = _run(cell, sense, ScriptedPick(), Empty(False), max_capture_failures=2)
    assert run.stop_reason == "capture_failed" and run.capture_failures == 2 and sense.calls == 2


def test_a_failed_spot_is_dropped_for_its_cycles_then_tried_again(cell):
    pick = ScriptedPick()
    look = [_c(0.40), _c(0.60)]
    _run(cell, ScriptedSense([look]), pick, Empty(False), max_idle_cycles=4,
         avoid=AvoidConfig(radius_m=0.03, cycles=2, policy="drop"))
    # 0.40 fails in cycle 1 → dropped in cycle 2 (0.60 fails); cycle 3: 0.40 is free again, 0.60 still dropped
    assert pick.tried == [0.40, 0.60, 0.40, 0.60]


def test_policy_last_tries_remembered_spots_after_the_others(cell):
    avoid = AvoidList(AvoidConfig(radius_m=0.03, policy="last"))
    avoid.add(np.array([0.40, 0.0, 0.05]), "no_seal")
    order = [round(float(c.point_base_m[0]), 2) for c in
             ordered_candidates([_c(0.40), _c(0.41), _c(0.60)], avoid, avoid.cfg)]
    assert order == [0.60, 0.40, 0.41]
    assert [round(float(c.point_base_m[0]), 2) for c in
            ordered_candidates([_c(0.40), _c(0.60)], avoid, AvoidConfig(policy="drop"))] == [0.60]
    assert len(list(ordered_candidates([_c(0.40), _c(0.60)], avoid, AvoidConfig(policy="keep"), limit=1))) == 1


def test_only_the_configured_reasons_are_remembered():
    avoid = AvoidList(AvoidConfig(reasons=("lost", "unreachable")))
    avoid.add(np.zeros(3), "no_seal")
    avoid.add(np.ones(3), "lost: gone")
    assert len(avoid.spots) == 1 and avoid.spots[0].reason.startswith("lost")
    avoid.age(), avoid.age(), avoid.age()
    assert not avoid.spots


@dataclass
class Rejector:
    """Rejects the first ``n`` candidates it sees (``retry`` as given), then passes them on refined."""

    n: int
    retry: bool = True
    name: str = "rejector"
    seen: int = 0

    def refine(self, candidate, ctx):
        self.seen += 1
        ctx.add(self.name, "calls", 1)
        if self.seen <= self.n:
            return Rejection(self.name, "lost: scripted", candidate, retry=self.retry)
        return candidate.but(self.name, point_base_m=candidate.point_base_m + [0.0, 0.0, 0.01])


def test_tries_per_candidate_retry_rejections_and_failed_picks(cell):
    pick = ScriptedPick(good={0.4})
    run = _run(cell, ScriptedSense([[_c(0.4)], []]), pick, Empty(True), refine=[Rejector(2)], tries_per_candidate=3)
    rec = run.records[0]
    assert rec.success and rec.tries == 1 and rec.stage == "scripted_pick"
    assert rec.metrics["rejector"]["calls"] == 3 and rec.candidate["stage"] == "rejector"
    assert rec.candidate["point_base_m"][2] == pytest.approx(0.06)
    run = _run(cell, ScriptedSense([[_c(0.4)], []]), ScriptedPick(good={0.4}), Empty(True),
               refine=[Rejector(5, retry=False)], tries_per_candidate=3)
    assert not run.records[0].executed and run.records[0].metrics["rejector"]["calls"] == 1
    assert run.records[0].reason.startswith("lost")


def test_an_unreachable_candidate_is_passed_over_for_the_next(cell):
    pick = ScriptedPick(good={0.5}, unreachable={0.4})
    run = _run(cell, ScriptedSense([[_c(0.4), _c(0.5)], []]), pick, Empty(True))
    assert [r.executed for r in run.records[:2]] == [False, True]
    assert run.records[0].reason.startswith("no_reachable_pose") and pick.tried == [0.5]


def test_looks_again_after_every_candidate_of_a_look_was_rejected(cell):
    sense = ScriptedSense([[_c(0.4)], [_c(0.5)], []])
    run = _run(cell, sense, ScriptedPick(good={0.5}), Empty(False), refine=[Rejector(1)], looks_per_cycle=3,
               max_idle_cycles=1)
    assert run.records[0].cycle == run.records[1].cycle == 1 and run.records[1].success
    assert run.records[1].metrics["scripted_sense"]["looks"] == 2  # the cycle's sense metrics add up


def test_rejected_cycle_limit(cell):
    run = _run(cell, ScriptedSense([[_c(0.4)]]), ScriptedPick(), Empty(False), refine=[Rejector(99)],
               max_rejected_cycles=1)
    assert run.stop_reason == "nothing_pickable" and run.cycles == 1 and run.attempts == 0


class Scorer(Observer):
    def __init__(self):
        self.events = []

    def on_cycle(self, cycle):
        self.events.append(("cycle", cycle))

    def on_select(self, candidate):
        self.events.append(("select", round(float(candidate.point_base_m[0]), 2)))
        return {"truth_x": float(candidate.point_base_m[0])}

    def on_record(self, record):
        return {"scored": record.index}

    def on_stop(self, run):
        self.events.append(("stop", run.stop_reason))


def test_observers_watch_and_score_but_do_not_steer(cell):
    obs = Scorer()
    run = _run(cell, ScriptedSense([[_c(0.4)], []]), ScriptedPick(good={0.4}), Empty(True), observers=[obs])
    assert obs.events == [("cycle", 1), ("select", 0.4), ("cycle", 2), ("stop", "bin_empty")]
    assert run.records[0].scores == {"truth_x": pytest.approx(0.4), "scored": 1}
    assert run.records[0].value("x") == 0.4 and run.records[0].value("truth_x") == pytest.approx(0.4)
    d = run.to_dict()
    assert d["stop_reason"] == "bin_empty" and d["records"][0]["metrics"]["scripted_pick"]["x"] == 0.4


def test_loop_config_rejects_bad_limits():
    with pytest.raises(ConfigError, match="max_idle_cycles"):
        LoopConfig(max_idle_cycles=0)
    with pytest.raises(ConfigError, match="policy"):
        AvoidConfig(policy="sometimes")


def test_stop_decision_is_a_pure_function_of_the_streaks():
    cfg = LoopConfig(max_idle_cycles=3, max_blind_cycles=2, max_capture_failures=2, max_rejected_cycles=2)
    s = Streaks()
    assert stop_decision("picked", s.after("picked"), cfg, True, "") is None
    assert stop_decision("empty", s, cfg, True, "floor matches")[0] == "bin_empty"
    s = s.after("nothing")
    assert stop_decision("nothing", s, cfg, True, "") is None
    s = s.after("nothing")
    assert stop_decision("nothing", s, cfg, True, "x")[0] == "nothing_pickable"
    assert stop_decision("nothing", s, cfg, False, "x")[0] == "bin_empty"  # no reference: perception decides
    s = Streaks().after("capture_failed").after("capture_failed")
    assert stop_decision("capture_failed", s, cfg, True, "") == ("capture_failed", "2 captures in a row failed")
    assert Streaks(idle=2).after("capture_failed").idle == 2  # a failed capture is not an idle cycle
    s = Streaks().after("failed").after("rejected").after("failed")
    assert (s.idle, s.rejected) == (3, 0) and stop_decision("failed", s, cfg, True, "")[0] == "nothing_pickable"
    assert stop_decision("rejected", Streaks().after("rejected").after("rejected"), cfg, True, "")[0] == \
        "nothing_pickable"


def test_candidates_all_held_back_by_the_avoid_list_leave_nothing_to_try(cell):
    pick = ScriptedPick()
    run = _run(cell, ScriptedSense([[_c(0.40)]]), pick, None, max_blind_cycles=1, max_idle_cycles=5,
               avoid=AvoidConfig(radius_m=0.03, cycles=5, policy="drop"))
    # cycle 1 fails at 0.40; cycle 2 sees only 0.40, held back: nothing to try, and no "empty" verdict from it
    assert pick.tried == [0.40] and run.cycles == 2
    assert run.stop_reason == "nothing_pickable" and "failed recently" in run.stop_detail


@dataclass
class ScriptedRecover:
    """Says it moved something ``n`` times, then finds nothing to do."""

    n: int
    name: str = "scripted_recover"
    calls: int = 0

    def recover(self, frames, ctx):
        self.calls += 1
        return f"press {self.calls}" if self.calls <= self.n else None


def _run_recovering(cell, sense, recover, **loop):
    pipe = Pipeline("test", sense, ScriptedPick(good={0.4}), (), Empty(False), LoopConfig(**loop), recover)
    return run_pipeline(cell, pipe)


def test_a_recovery_runs_when_nothing_could_be_picked_and_the_next_look_is_a_new_one(cell):
    recover = ScriptedRecover(2)
    run = _run_recovering(cell, ScriptedSense([[], [_c(0.4)], []]), recover, max_blind_cycles=2, max_idle_cycles=9)
    # cycle 1: nothing → press 1; cycle 2: picked; cycles 3, 4: nothing → press 2, then nothing to do;
    # cycle 5: nothing again → the blind limit (2 cycles with nothing to try and nothing moved)
    assert run.picked == 1 and run.recoveries == 2 and recover.calls == 4
    assert run.stop_reason == "nothing_pickable" and run.summary()["recoveries"] == 2


def test_recoveries_are_bounded_per_run(cell):
    recover = ScriptedRecover(99)
    run = _run_recovering(cell, ScriptedSense([[]]), recover, max_recoveries=3, max_blind_cycles=2,
                          max_idle_cycles=99)
    assert run.recoveries == 3 and recover.calls == 3 and run.stop_reason == "nothing_pickable"
    with pytest.raises(ConfigError, match="max_recoveries"):
        LoopConfig(max_recoveries=-1)
