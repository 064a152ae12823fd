"""``binpick bench soak --via serve``: the soak driven through the vision service's sockets, as a robot
program would: ``serve --sim``'s digital twin (faults injected by its cell), the reference robot client
(:func:`binpick.service.client.pick_until_empty`) as the program, the bin refilled between runs.

What the program and the service see is all that counts as detection: a frame the service's guard dropped
(corrupt frames), a ``CAPTURE_FAILED`` reply (capture failures), a ``PROTECTIVE_STOP`` reply followed by
``RECOVER`` (protective stops), the pick's vacuum check failing (suction failures: ``no_seal``; slips:
``dropped_*``; these are matched by count, since a program has no cell clock). The twin's fault log and
its parts score the run afterwards.
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from collections.abc import Callable

from binpick.bench.soak import (FAULT_KINDS, LIGHTS, SoakConfig, fds_now, memory_report, memory_sample, part_counts,
                                soak_cell_config)
from binpick.service.client import ProgramConfig, RobotClient, VisionClient, pick_until_empty
from binpick.service.server import ServeOptions, start_service
from binpick.service.sim_twin import sim_service

__all__ = ["run_service_soak"]


def _detected(kind: str, injected: int, run, stale: int) -> int:
    seen = {"corrupt_frame": stale, "capture_failure": run.capture_failures, "protective_stop": run.stops_recovered,
            "suction_failure": run.reasons.get("no_seal", 0),
            "slip": run.reasons.get("dropped_in_transport", 0) + run.reasons.get("dropped_during_lift", 0)}
    return min(injected, seen.get(kind, 0)) if kind != "bump" else injected  # every pick follows a fresh LOOK


def run_service_soak(cfg: SoakConfig, say: Callable[[str], None] = lambda _m: None,
                     progress: Callable[[int, int], None] = lambda _d, _n: None) -> dict:
    """The soak through ``serve --sim`` (see the module docstring); the same report keys as the in-process
    soak, with ``via: serve``."""
    cell_cfg = soak_cell_config(cfg, say)
    t_on = time.perf_counter()
    svc, cell, sim = sim_service(cfg.recipe, cell_cfg, [], say=say)
    onboarding_s = time.perf_counter() - t_on
    running = start_service(svc, ServeOptions(http_port=0, robot_port=0, twin_port=0), twin_cell=cell)
    vision = VisionClient("127.0.0.1", running.robot_port)
    robot = RobotClient("127.0.0.1", running.twin_port)
    faults = {k: Counter() for k in FAULT_KINDS}
    parts, stops, reasons = Counter(), Counter(), Counter()
    samples: list[dict] = []
    done = picked = bins = 0
    fds_start = fds_now()
    t0 = time.perf_counter()
    t_cell0 = cell.time_s()
    cell_s = 0.0

    samples.append(memory_sample(done, t0))
    try:
        while done < cfg.picks:
            if bins:
                with svc.lock:
                    cell._run(lambda b=bins: sim.reset(cfg.seed + b, light=LIGHTS[b % len(LIGHTS)]))
                t_cell0 = cell.time_s()
            bins += 1
            n_log, n_stale = len(sim.fault_log), svc.counts["stale_frames"]
            run = pick_until_empty(vision, robot, dataclasses.replace(ProgramConfig(), max_cycles=4 * cfg.n_parts + 20,
                                                                      max_attempts=cfg.picks - done),
                                   lambda m: progress(done + int(m.split()[1].rstrip(":")), cfg.picks)
                                   if m.startswith("attempt ") else None)
            done += run.attempts
            picked += run.picked
            cell_s += cell.time_s() - t_cell0
            stops[run.stop] += 1
            reasons.update({k: v for k, v in run.reasons.items() if k != "picked"})
            injected = Counter(str(f["kind"]) for f in sim.fault_log[n_log:])
            stale = svc.counts["stale_frames"] - n_stale
            for k in FAULT_KINDS:
                d = _detected(k, injected[k], run, stale)
                faults[k].update(injected=injected[k], detected=d, recovered=d if run.stop != "capture_failed" else 0)
            parts.update(cell._run(lambda: part_counts(sim)))
            samples.append(memory_sample(done, t0))
            say(f"bin {bins}: {run.picked}/{run.attempts} picked, {run.stop}; {done}/{cfg.picks} picks")
        fds_end = fds_now()  # with the service still up, as at the start
    finally:
        vision.close()
        robot.close()
        running.stop()
    samples.append(memory_sample(done, t0))
    return {
        "via": "serve", "recipe": cfg.recipe, "picks": done, "picked": picked,
        "success_rate": picked / done if done else None,
        "faults": {k: {"injected": c["injected"], "detected": c["detected"], "recovered": c["recovered"]}
                   for k, c in faults.items()},
        "faults_total": {k: sum(faults[f][k] for f in FAULT_KINDS) for k in ("injected", "detected", "recovered")},
        "parts": {k: int(parts[k]) for k in ("total", "in_tray", "in_bin", "fell_out", "unaccounted")},
        "bins": bins, "crashes": 0, "stop_reasons": dict(stops), "failure_reasons": dict(reasons),
        **memory_report(samples, cfg.warmup_picks),
        "fds_start": fds_start, "fds_end": fds_end, "fds_after_stop": fds_now(), "samples": samples,
        "wall_s": round(time.perf_counter() - t0, 1), "cell_s": round(cell_s, 1),
        "onboarding_s": round(onboarding_s, 1),
        "config": {"faults": dataclasses.asdict(cfg.faults), "parts": list(cfg.parts), "n_parts": cfg.n_parts,
                   "seed": cfg.seed, "noise_sigma_dn": cfg.noise_sigma_dn, "contamination": cfg.contamination},
    }
