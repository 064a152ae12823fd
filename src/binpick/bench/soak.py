"""``binpick bench soak``: continuous picking with faults injected at realistic rates, the bin refilled
whenever a run ends, measuring what binpick detects and recovers from, where every part ends up, and
whether memory and file descriptors stay flat.

The recipe sees only the :class:`~binpick.cell.interface.Cell` protocol, through one
:class:`~binpick.pipeline.frame_guard.FrameGuard` held over the whole soak. The simulator's log of what it
injected (:attr:`SimCell.fault_log`) and its parts' states score the run afterwards; they never steer it.

A fault counts as **detected** when binpick's own signals show it: a stale frame dropped by the frame
guard (corrupt frames), the pick that met it failing on the vacuum switch (suction failures: ``no_seal``;
slips: ``dropped_*``), a ``capture_failed`` event (capture failures), the pick ending ``protective_stop``
or the loop's own ``protective_stop`` event for a move outside a pick (protective stops), a fresh look
before the next pick (bumps). It counts as **recovered** when, after it,
the loop went on and picked again (or ended its bin normally) with the robot in service.
"""

from __future__ import annotations

import dataclasses
import os
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from binpick.bench.compare import SUCTION_PARTS
from binpick.bench.timing import rss_mb
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import FaultConfig, SimCellConfig
from binpick.config_override import apply_overrides
from binpick.errors import ConfigError
from binpick.pipeline.frame_guard import FrameGuard
from binpick.pipeline.loop import run_pipeline
from binpick.pipeline.record import PipelineRun, reason_kind
from binpick.recipes.registry import get_recipe
from binpick.wiring.camera_models import CameraModelsConfig, with_camera_models
from binpick.wiring.sim import recipe_cell_config, sim_workcell

__all__ = ["DEFAULT_FAULTS", "FAULT_KINDS", "SoakConfig", "parse_faults", "run_soak", "score_bin",
           "soak_cell_config", "part_counts", "fds_now", "memory_sample", "memory_report"]

DEFAULT_FAULTS = FaultConfig(corrupt_frame_rate=0.02, suction_failure_rate=0.02, slip_rate=0.01,
                             bump_every_picks=50, capture_failure_rate=0.01, protective_stop_rate=0.003)
"""The soak's default faults: 2 % corrupt frames and 2 % suction failures (seed 001's rates), 1 % slips in
transport, a bump every 50 picks, 1 % failed captures (half of them timing out), and a protective stop in
0.3 % of arm moves (about one pick in 50)."""

FAULT_KINDS = ("corrupt_frame", "suction_failure", "slip", "bump", "capture_failure", "protective_stop")
_RUINS_PICK = ("suction_failure", "slip", "protective_stop")  # a pick that met one of these is the fault's


def parse_faults(text: str) -> FaultConfig:
    """``default``, ``none``, or ``key=value,...`` over no faults (keys of
    :class:`~binpick.cell.sim.config.FaultConfig`, e.g. ``slip_rate=0.05,bump_every_picks=20``)."""
    t = text.strip()
    if t == "default":
        return DEFAULT_FAULTS
    if t == "none":
        return FaultConfig()
    return apply_overrides(FaultConfig(), [p.strip() for p in t.split(",") if p.strip()])


@dataclass(frozen=True)
class SoakConfig:
    """A soak.

    Attributes:
        picks: picks to run (executed attempts), over as many bins as that takes.
        recipe: the recipe that picks (a suction recipe).
        parts: the bins' mixture; n_parts per bin.
        seed: bin ``k`` is seed ``seed + k``; lights cycle strong, weak, mixed.
        faults: what the cell injects.
        noise_sigma_dn: the cameras' sensor noise (8-bit numbers); a real camera's, which the frame guard
            needs to tell a stale band from a still scene.
        contamination: foreign objects and stains in the bins.
        warmup_picks: resident memory's growth is measured from the first sample after this many picks.
        sample_every_picks: how often memory and descriptors are sampled.
    """

    picks: int = 1000
    recipe: str = "binpick"
    parts: tuple[str, ...] = SUCTION_PARTS
    n_parts: int = 12
    seed: int = 0
    faults: FaultConfig = DEFAULT_FAULTS
    noise_sigma_dn: float = 2.0
    contamination: bool = True
    warmup_picks: int = 100
    sample_every_picks: int = 10
    cameras: CameraModelsConfig = field(default_factory=CameraModelsConfig)

    def __post_init__(self) -> None:
        if self.picks < 1 or self.n_parts < 1:
            raise ConfigError(f"a soak needs picks >= 1 and n_parts >= 1, got {self.picks} and {self.n_parts}")


def _record_windows(run: PipelineRun) -> list[tuple[float, float, object]]:
    """``(start, end, record)`` in cell time for every record of the run."""
    out, start = [], run.t0_s
    for r in run.records:
        out.append((start, r.t_s, r))
        start = r.t_s
    return out


def score_bin(run: PipelineRun, injected: list[dict]) -> tuple[dict[str, Counter], set[int]]:
    """Per fault kind ``Counter(injected, detected, recovered)`` for one run, and the attempt numbers of the
    picks the faults ruined (see the module docstring for what counts)."""
    windows = _record_windows(run)
    executed = [(a, b, r) for a, b, r in windows if r.executed]
    looks = [e.t_s for e in run.events if e.kind == "look"]
    stale = [e.t_s for e in run.events if e.kind == "stale_frame"]
    failed_captures = [e.t_s for e in run.events if e.kind == "capture_failed"]
    stops = [(e.t_s, e.detail.startswith("recovered")) for e in run.events if e.kind == "protective_stop"]
    ended_normally = run.stop_reason in ("bin_empty", "attempt_limit", "nothing_pickable")
    out = {k: Counter() for k in FAULT_KINDS}
    ruined: set[int] = set()

    def carried_on(t: float) -> bool:
        """The loop picked again after ``t``, or ended its bin normally."""
        return any(a >= t for a, _b, _r in executed) or ended_normally

    def pick_at(t: float):
        return next((r for a, b, r in executed if a < t <= b + 1e-9), None)

    for f in injected:
        kind, t = str(f["kind"]), float(f["t_s"])
        c = out[kind]
        c["injected"] += 1
        detected = False
        if kind == "corrupt_frame":
            detected = any(abs(s - t) < 1e-9 for s in stale)
        elif kind == "capture_failure":
            detected = any(t - 1e-9 <= s <= t + 5.0 for s in failed_captures)
        elif kind == "bump":
            # the next pick after the bump was planned on a look taken after it (inside that pick's window)
            nxt = next((b for a, b, _r in executed if a >= t - 1e-9), None)
            detected = any(t <= lk and (nxt is None or lk <= nxt + 1e-9) for lk in looks) or nxt is None
        elif kind == "protective_stop" and any(t - 1e-9 <= s <= t + 30.0 for s, _ok in stops):
            ok = next(ok for s, ok in stops if t - 1e-9 <= s <= t + 30.0)  # the loop recovered it, outside a pick
            c["detected"] += 1
            c["recovered"] += int(ok and carried_on(t))
            continue
        else:
            r = pick_at(t)
            if r is not None:
                ruined.add(int(r.attempt))
                k = reason_kind(r.reason)
                detected = (kind == "suction_failure" and k in ("no_seal", "protective_stop")) or \
                           (kind == "slip" and k.startswith("dropped")) or \
                           (kind == "protective_stop" and k == "protective_stop"
                            and "recovery failed" not in r.reason)
        if detected:
            c["detected"] += 1
            if carried_on(t):
                c["recovered"] += 1
    return out, ruined


LIGHTS = ("strong", "weak", "mixed")


def soak_cell_config(cfg: SoakConfig, say: Callable[[str], None] = lambda _m: None) -> SimCellConfig:
    """The soak's cell: its parts, faults, the cameras' sensor noise, the recipe's tool, calibrated models."""
    entry = get_recipe(cfg.recipe)
    if entry.needs.tool_kind != "suction":
        raise ConfigError(f"the soak runs suction recipes; {cfg.recipe} picks with the {entry.needs.tool_kind} tool")
    base = SimCellConfig(parts=cfg.parts, n_parts=cfg.n_parts, seed=cfg.seed, light=LIGHTS[0],
                         contamination=cfg.contamination, faults=cfg.faults)
    base = dataclasses.replace(base, cameras=tuple(dataclasses.replace(c, noise_sigma_dn=cfg.noise_sigma_dn)
                                                   for c in base.cameras))
    base = recipe_cell_config(base, entry.needs.tool_kind, entry.needs.overhead_depth_px)
    return with_camera_models(base, cfg.cameras, say)


def fds_now() -> int:
    """Open file descriptors of this process (-1 where /proc is absent)."""
    try:
        return len(os.listdir("/proc/self/fd"))
    except OSError:
        return -1


def part_counts(cell: SimCell) -> Counter:
    """Where the bin's parts are now (ground truth): in the tray, in the bin, fallen out, or unaccounted for
    (still on the tool after the run, or in no known place)."""
    held = cell.held_part()
    states = [p for p in cell.part_states()]
    c = Counter("unaccounted" if p.id == held or p.status not in ("in_tray", "in_bin", "lost") else p.status
                for p in states)
    return Counter(total=len(states), in_tray=c["in_tray"], in_bin=c["in_bin"], fell_out=c["lost"],
                   unaccounted=c["unaccounted"])


def memory_sample(picks: int, t0: float) -> dict:
    """One sample of the process after ``picks`` picks: resident memory, open descriptors, wall time since
    ``t0`` (``time.perf_counter()``)."""
    return {"picks": picks, "rss_mb": round(rss_mb(), 2), "fds": fds_now(), "wall_s": round(time.perf_counter() - t0, 2)}


def memory_report(samples: list[dict], warmup_picks: int) -> dict:
    """``rss_mb`` (start, after warm-up, end, max) and ``rss_growth_mb`` from the samples."""
    warm = [s for s in samples if s["picks"] >= warmup_picks] or samples[-1:]
    rss = [s["rss_mb"] for s in samples]
    return {"rss_mb": {"start": rss[0], "after_warmup": warm[0]["rss_mb"], "end": rss[-1], "max": max(rss)},
            "rss_growth_mb": round(rss[-1] - warm[0]["rss_mb"], 2)}


def run_soak(cfg: SoakConfig, say: Callable[[str], None] = lambda _m: None,
             progress: Callable[[int, int], None] = lambda _d, _n: None) -> dict:
    """Run the soak (see the module docstring); returns the report (``binpick bench soak``'s JSON)."""
    entry = get_recipe(cfg.recipe)
    cell_cfg = soak_cell_config(cfg, say)
    lights = LIGHTS
    rcfg = entry.config([])
    t_wall0 = time.perf_counter()
    models = entry.onboard(sim_workcell(cell_cfg), rcfg, cfg.parts, say)  # a healthy cell: faults off
    onboarding_s = time.perf_counter() - t_wall0
    sim = SimCell(cell_cfg)
    guard = FrameGuard(sim, lambda _e: None, 2)
    pipeline = entry.build(guard, models, rcfg)
    faults = {k: Counter() for k in FAULT_KINDS}
    parts, stops, reasons = Counter(), Counter(), Counter()
    ruined_total, picked_unruined, attempts_unruined = 0, 0, 0
    samples: list[dict] = []
    done = picked = crashes = 0
    crash_log: list[str] = []
    cell_s = 0.0
    fds_start = fds_now()
    t0 = time.perf_counter()
    bins = 0

    samples.append(memory_sample(done, t0))
    while done < cfg.picks:
        if bins:
            sim.reset(cfg.seed + bins, light=lights[bins % len(lights)])  # refill: a new bin of parts
        bins += 1
        n_log = len(sim.fault_log)
        loop = dataclasses.replace(pipeline.loop, max_attempts=cfg.picks - done)
        run_cfg = dataclasses.replace(pipeline, loop=loop)
        counted = [done]

        def on_say(msg: str) -> None:
            if msg.startswith("attempt "):
                counted[0] += 1
                progress(counted[0], cfg.picks)
                if counted[0] % cfg.sample_every_picks == 0:
                    samples.append(memory_sample(counted[0], t0))

        try:
            run = run_pipeline(guard, run_cfg, (), on_say)
        except Exception as e:  # noqa: BLE001 — a crash is what the soak counts; the next bin goes on
            crashes += 1
            crash_log.append(f"bin {bins}: {type(e).__name__}: {e} | {traceback.format_exc(limit=3)[-400:]}")
            say(f"bin {bins}: crashed: {type(e).__name__}: {e}")
            try:
                sim.recover()
            except Exception:  # noqa: BLE001 — the reset of the next bin starts clean anyway
                pass
            done = counted[0]
            continue
        done += run.attempts
        picked += run.picked
        cell_s += run.sim_s
        stops[run.stop_reason] += 1
        reasons.update(reason_kind(r.reason) for r in run.records if r.executed and not r.success)
        per_kind, ruined = score_bin(run, sim.fault_log[n_log:])
        for k, c in per_kind.items():
            faults[k].update(c)
        ruined_total += len(ruined)
        for r in run.records:
            if r.executed and int(r.attempt) not in ruined:
                attempts_unruined += 1
                picked_unruined += int(r.success)
        parts.update(part_counts(sim))
        say(f"bin {bins}: {run.picked}/{run.attempts} picked, {run.stop_reason}; {done}/{cfg.picks} picks")
    samples.append(memory_sample(done, t0))
    wall_s = time.perf_counter() - t0
    return {
        "recipe": cfg.recipe, "picks": done, "picked": picked,
        "success_rate": picked / done if done else None,
        "success_rate_unruined": picked_unruined / attempts_unruined if attempts_unruined else None,
        "ruined_picks": ruined_total,
        "faults": {k: {"injected": c["injected"], "detected": c["detected"], "recovered": c["recovered"]}
                   for k, c in faults.items()},
        "faults_total": {k: sum(faults[f][k] for f in FAULT_KINDS) for k in ("injected", "detected", "recovered")},
        "parts": {k: int(parts[k]) for k in ("total", "in_tray", "in_bin", "fell_out", "unaccounted")},
        "bins": bins, "crashes": crashes, "crash_log": crash_log,
        "stop_reasons": dict(stops), "failure_reasons": dict(reasons),
        **memory_report(samples, cfg.warmup_picks),
        "fds_start": fds_start, "fds_end": fds_now(),
        "samples": samples,
        "wall_s": round(wall_s, 1), "cell_s": round(cell_s, 1),
        "picks_per_hour_cell": round(3600 * picked / cell_s, 1) if cell_s else None,
        "onboarding_s": round(onboarding_s, 1),
        "config": {"faults": dataclasses.asdict(cfg.faults), "parts": list(cfg.parts), "n_parts": cfg.n_parts,
                   "seed": cfg.seed, "noise_sigma_dn": cfg.noise_sigma_dn, "contamination": cfg.contamination},
    }
