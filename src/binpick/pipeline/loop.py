"""The one pick loop every recipe runs: cycles of sense → refine → execute until the loop decides to stop.

The loop owns what the recipes used to write each for themselves: the avoid
list (a failed spot is not tried again for a few cycles), the retry and idle
limits, the stop decision and the per-candidate records. It decides by itself
that the bin is empty: a cycle found nothing to pick *and* the bin matches its
empty reference (the recipe's :class:`~binpick.pipeline.stages.EmptyCheck`).
Nothing here reads a simulator's ground truth; observers may watch and score.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

from binpick.cell.interface import Cell
from binpick.errors import CellError, ProtectiveStopError
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.observer import Observer
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.pipeline.frame_guard import FrameGuard
from binpick.pipeline.record import AttemptRecord, PipelineRun, RunEvent, StopReason
from binpick.pipeline.stages import Rejection, StageContext

__all__ = ["run_pipeline", "ordered_candidates", "Streaks", "stop_decision"]

log = logging.getLogger(__name__)
Say = Callable[[str], None]


def ordered_candidates(candidates: Iterable[Candidate], avoid: AvoidList, cfg: AvoidConfig,
                       limit: int | None = None) -> Iterator[Candidate]:
    """The candidates in the order to try them, lazily: with policy ``drop`` those at remembered spots are
    left out, with ``last`` they come after all others, with ``keep`` the order is perception's; at most
    ``limit`` of them."""
    deferred: list[Candidate] = []
    n = 0
    for c in candidates:
        if limit is not None and n >= limit:
            return
        if cfg.policy != "keep" and avoid.near(c.point_base_m):
            if cfg.policy == "last":
                deferred.append(c)
            continue
        n += 1
        yield c
    for c in deferred:
        if limit is not None and n >= limit:
            return
        n += 1
        yield c


@dataclass(frozen=True)
class Streaks:
    """Cycles in a row: without a delivered part (``idle``), with nothing to try (``blind``: no candidate, or
    every one held back by the avoid list), with every candidate tried rejected (``rejected``), and failed
    captures (``captures``)."""

    idle: int = 0
    blind: int = 0
    rejected: int = 0
    captures: int = 0

    def after(self, outcome: str) -> Streaks:
        """The streaks after a cycle that ended with ``outcome`` (see :meth:`_Loop._cycle`)."""
        if outcome == "capture_failed":
            return dataclasses.replace(self, captures=self.captures + 1)
        if outcome == "picked":
            return Streaks()
        if outcome == "recovered":  # something was moved: the next look is a new one
            return Streaks(self.idle + 1, 0, 0, 0)
        return Streaks(self.idle + 1, self.blind + 1 if outcome in ("nothing", "held") else 0,
                       self.rejected + 1 if outcome == "rejected" else 0, 0)


def stop_decision(outcome: str, streaks: Streaks, cfg: LoopConfig, has_reference: bool,
                  empty_why: str) -> tuple[StopReason, str] | None:
    """Whether the loop stops after a cycle: ``(stop_reason, detail)``, or None to go on."""
    if outcome == "empty":
        return "bin_empty", empty_why
    if streaks.captures >= cfg.max_capture_failures:
        return "capture_failed", f"{streaks.captures} captures in a row failed"
    if outcome in ("capture_failed", "picked"):
        return None
    if cfg.max_rejected_cycles is not None and streaks.rejected >= cfg.max_rejected_cycles:
        return "nothing_pickable", (f"every candidate was rejected before a pick for {streaks.rejected} cycle(s) "
                                    f"({empty_why})")
    if streaks.blind >= cfg.max_blind_cycles:
        if outcome == "held":
            return "nothing_pickable", (f"nothing to try for {streaks.blind} cycle(s): every candidate lies where a "
                                        f"pick failed recently ({empty_why})")
        if not has_reference:
            return "bin_empty", (f"nothing recognised as a part for {streaks.blind} cycles (no empty-bin reference: "
                                 "perception alone decided)")
        return "nothing_pickable", (f"nothing recognised as a part for {streaks.blind} cycles, but the bin is not "
                                    f"empty ({empty_why})")
    if streaks.idle >= cfg.max_idle_cycles:
        return "nothing_pickable", f"{streaks.idle} cycles in a row without a delivered part"
    return None


class _Clock:
    """Cell and wall time since the last mark."""

    def __init__(self, cell: Cell) -> None:
        self.cell = cell
        self.start = self.last = (time.perf_counter(), cell.time_s())

    def lap(self) -> tuple[float, float]:
        now = (time.perf_counter(), self.cell.time_s())
        sim, wall = now[1] - self.last[1], now[0] - self.last[0]
        self.last = now
        return sim, wall

    def total(self) -> tuple[float, float]:
        return self.cell.time_s() - self.start[1], time.perf_counter() - self.start[0]


def run_pipeline(cell: Cell, pipeline: Pipeline, observers: Sequence[Observer] = (),
                 say: Say = lambda _m: None) -> PipelineRun:
    """Pick with ``pipeline`` until the loop stops; the arm ends at home.

    Args:
        cell: the robot and cameras (only the :class:`~binpick.cell.interface.Cell` protocol is used).
        pipeline: the recipe's stages and limits.
        observers: watch the run (a bench scores attempts there); they cannot change it.
        say: progress messages (one per record).

    Returns:
        The records and the stop reason (:class:`~binpick.pipeline.record.PipelineRun`).
    """
    return _Loop(cell, pipeline, observers, say).run()


class _Loop:
    def __init__(self, cell: Cell, pipeline: Pipeline, observers: Sequence[Observer], say: Say) -> None:
        self.p, self.observers, self.say = pipeline, tuple(observers), say
        self.cfg = pipeline.loop
        self.events: list[RunEvent] = []
        if isinstance(cell, FrameGuard):  # the caller's guard, remembering frames across runs
            cell.on_event = self.events.append
            self.cell: Cell = cell
        else:
            self.cell = FrameGuard(cell, self.events.append, self.cfg.stale_frame_retries) if self.cfg.check_frames \
                else cell
        self.ctx = StageContext(self.cell, AvoidList(self.cfg.avoid))
        self.records: list[AttemptRecord] = []
        self.clock = _Clock(cell)
        self.t0_s = cell.time_s()
        self.capture_failures = 0
        self.recoveries = 0
        self.empty_why = "not checked"

    # ------------------------------------------------------------------ run
    def run(self) -> PipelineRun:
        for o in self.observers:
            o.on_start()
        stop, detail, cycle = "attempt_limit", "the cycle bound was reached", 0
        streaks = Streaks()
        for cycle in range(1, self.cfg.max_cycles + 1):
            if self._attempts() >= self.cfg.max_attempts:
                stop, detail, cycle = "attempt_limit", f"{self.cfg.max_attempts} picks were run", cycle - 1
                break
            try:
                outcome = self._cycle(cycle)
            except ProtectiveStopError as e:  # a move outside a pick (homing for a look, a recovery) stopped
                outcome = self._after_protective_stop(cycle, e)
            streaks = streaks.after(outcome)
            decision = stop_decision(outcome, streaks, self.cfg, self.p.empty is not None, self.empty_why)
            if decision is not None:
                stop, detail = decision
                break
        self._go_home()
        sim, wall = self.clock.total()
        run = PipelineRun(tuple(self.records), stop, detail, cycle, self.capture_failures, sim, wall,
                          self.recoveries, tuple(self.events), self.t0_s)
        for o in self.observers:
            o.on_stop(run)
        return run

    def _attempts(self) -> int:
        return sum(r.executed for r in self.records)

    # ---------------------------------------------------------------- cycle
    def _cycle(self, cycle: int) -> str:
        """One cycle: ``"picked"``, ``"failed"`` (a pick ran and failed), ``"empty"`` (nothing was picked and
        the bin matches its empty reference), ``"rejected"`` (candidates were tried, none picked), ``"held"``
        (every candidate lay at a spot that failed recently: nothing to try), ``"nothing"`` (no candidate) or
        ``"capture_failed"``."""
        self.ctx.begin_cycle(cycle)
        self.ctx.avoid.age()
        self.p.begin_cycle()
        for o in self.observers:
            o.on_cycle(cycle)
        seen_any = held_any = tried_any = False
        frames: tuple = ()
        for _look in range(self.cfg.looks_per_cycle):
            self.ctx.sensing(True)
            self.events.append(RunEvent("look", self.cell.time_s()))
            try:
                perception = self.p.sense.sense(self.ctx)
            except ProtectiveStopError:
                raise
            except CellError as e:
                self.capture_failures += 1
                self.events.append(RunEvent("capture_failed", self.cell.time_s(), str(e)))
                log.warning("cycle %d: capture failed: %s", cycle, e)
                return "capture_failed"
            finally:
                self.ctx.sensing(False)
            for o in self.observers:
                o.on_perceived(perception)
            frames = perception.frames
            produced = [0]  # candidates perception gave, those the avoid list holds back included

            def counted(candidates):
                for c in candidates:
                    produced[0] += 1
                    yield c

            tried = 0
            for candidate in ordered_candidates(counted(perception.candidates), self.ctx.avoid, self.cfg.avoid,
                                                self.cfg.candidates_per_look):
                tried += 1
                record = self._try(cycle, candidate)
                if record.executed:
                    return "picked" if record.success else "failed"
            seen = produced[0] > 0
            seen_any = seen_any or seen
            held_any = held_any or (seen and not tried)
            tried_any = tried_any or tried > 0
            # Nothing was picked from this look: is the bin empty? (A look that found nothing, or whose every
            # candidate was rejected or held back, is where the last part has gone.)
            empty, self.empty_why = self._empty()
            if empty:
                return "empty"
            if not seen:
                break
        if self._recover(cycle, frames):
            return "recovered"
        if tried_any:
            return "rejected"
        return "held" if held_any else "nothing"

    def _recover(self, cycle: int, frames: tuple) -> bool:
        """After a cycle that picked nothing, in a bin that is not empty: the pipeline's recovery, within
        the run's budget. True when it did something."""
        if self.p.recover is None or self.recoveries >= self.cfg.max_recoveries:
            return False
        try:
            done = self.p.recover.recover(frames, self.ctx)
        except ProtectiveStopError:
            raise
        except CellError as e:
            log.warning("cycle %d: recovery %s failed: %s", cycle, self.p.recover.name, e)
            return False
        if done:
            self.recoveries += 1
            self.say(f"cycle {cycle}: {self.p.recover.name}: {done}")
        return bool(done)

    def _try(self, cycle: int, candidate: Candidate) -> AttemptRecord:
        """Refine, plan and pick one candidate (again after a failed pick, up to the tries limit)."""
        scores: dict[str, object] = {}
        for o in self.observers:
            scores.update(o.on_select(candidate) or {})
        latest, stage, reason = candidate, self.p.execute.name, ""
        executed, success, tries, spot = False, False, 0, candidate.point_base_m
        remember = True
        for _ in range(self.cfg.tries_per_candidate):
            result = self._refined(latest)
            if isinstance(result, Rejection):
                latest, stage, reason = result.candidate, result.stage, result.reason
                spot, remember = result.spot_base_m, result.remember
                if not result.retry:
                    break
                continue
            latest, stage = result, self.p.execute.name
            plan = self.p.execute.plan(result, self.ctx)
            if plan is None:
                reason = "no_reachable_pose: no collision-free, reachable pick of the candidate"
                spot, remember = result.point_base_m, True
                continue
            outcome = self.p.execute.execute(result, plan, self.ctx)
            executed, tries = True, tries + 1
            success, reason, spot, remember = outcome.success, outcome.reason, result.point_base_m, True
            if success:
                break
        if not success and remember:
            self.ctx.avoid.add(spot, reason)
        sim, wall = self.clock.lap()
        attempt = self._attempts() + 1 if executed else None
        record = AttemptRecord(len(self.records) + 1, cycle, executed, attempt, success, reason, stage,
                               latest.summary(), tries, sim, wall, self.ctx.take_metrics(), scores,
                               self.cell.time_s())
        for o in self.observers:
            extra = o.on_record(record)
            if extra:
                record = dataclasses.replace(record, scores={**record.scores, **extra})
        self.records.append(record)
        if executed:
            self.say(f"attempt {attempt}: {reason}")
        return record

    def _refined(self, candidate: Candidate) -> Candidate | Rejection:
        for stage in self.p.refine:
            result = stage.refine(candidate, self.ctx)
            if isinstance(result, Rejection):
                return result
            candidate = result
        return candidate

    # ----------------------------------------------------------------- stop
    def _empty(self) -> tuple[bool, str]:
        if self.p.empty is None:
            return False, "no empty-bin reference to compare with"
        try:
            return self.p.empty.is_empty(self.ctx)
        except ProtectiveStopError:
            raise
        except CellError as e:
            self.capture_failures += 1
            self.events.append(RunEvent("capture_failed", self.cell.time_s(), f"empty-bin check: {e}"))
            return False, f"the empty-bin check could not capture: {e}"

    def _after_protective_stop(self, cycle: int, e: ProtectiveStopError) -> str:
        """Recover the robot (clear the stop, tool off, home); the cycle's outcome."""
        try:
            self.cell.recover()
        except CellError as again:
            self.events.append(RunEvent("protective_stop", self.cell.time_s(), f"{e}; recovery failed: {again}"))
            log.warning("cycle %d: protective stop, and recovery failed: %s", cycle, again)
            return "capture_failed"  # counts towards the capture-failure stop: the cell is out of service
        self.events.append(RunEvent("protective_stop", self.cell.time_s(), f"recovered: {e}"))
        log.warning("cycle %d: protective stop outside a pick; recovered and homed: %s", cycle, e)
        return "recovered"

    def _go_home(self) -> None:
        try:
            self.cell.home()
        except ProtectiveStopError:
            try:
                self.cell.recover()
            except CellError as e:
                log.warning("could not recover the arm after the run: %s", e)
        except CellError as e:  # the run's results stand; the next run starts by homing again
            log.warning("could not move the arm home after the run: %s", e)
