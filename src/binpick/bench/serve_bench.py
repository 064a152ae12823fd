"""``binpick bench serve``: the vision service measured over the digital twin.

1. **Twin**: the reference robot program (:func:`~binpick.service.client.pick_until_empty`) empties a
   simulated bin through the robot socket and the twin's robot-side socket; scored after the run against
   the simulator's part states (the program itself sees only the sockets).
2. **Replay**: perception re-run on the twin's recorded cycles; how many reproduce every candidate.
3. **Load**: ``requests`` ``POST /detect`` uploads of a 640×480 RGB-D frame (the twin's first look) from
   ``clients`` concurrent clients on loopback: latency percentiles, errors, resident memory growth after
   ``warmup`` requests (this process: the service and its clients).
4. **Fuzz**: Schemathesis drives the HTTP API from its own OpenAPI schema: cases tried, responses ≥ 500,
   and whether the service still answers.
"""

from __future__ import annotations

import dataclasses
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.bench.timing import rss_mb
from binpick.errors import ConfigError

__all__ = ["ServeBenchConfig", "bench_serve"]

Say = Callable[[str], None]


@dataclass(frozen=True)
class ServeBenchConfig:
    """What the serve bench runs (``--quick`` shrinks every count)."""

    requests: int = 1000
    clients: int = 4
    warmup: int = 100
    fuzz_examples: int = 40  # per API operation
    twin_parts: int = 20
    parts: tuple[str, ...] = ("cuboid", "cube", "octagonal_prism")
    replay_cycles: int = 20
    seed: int = 0

    def __post_init__(self) -> None:
        if self.requests < 1 or self.clients < 1 or not 0 <= self.warmup < self.requests:
            raise ConfigError("serve bench: requests and clients must be >= 1 and 0 <= warmup < requests")

    @classmethod
    def quick(cls) -> ServeBenchConfig:
        return cls(requests=200, warmup=40, fuzz_examples=10, twin_parts=8, replay_cycles=8)


def _twin(running, sim, say: Say) -> dict:
    from binpick.service.client import RobotClient, VisionClient, pick_until_empty

    t_cell, t0 = sim.time_s(), time.perf_counter()
    with VisionClient(running.host, running.robot_port) as v, RobotClient(running.host, running.twin_port) as r:
        run = pick_until_empty(v, r, say=say)
    states = sim.part_states()
    in_tray = sum(s.status == "in_tray" for s in states)
    return {"parts": len(states), "attempts": run.attempts, "picked_reported": run.picked,
            "success_rate": round(run.success_rate, 4), "delivered": in_tray,
            "clearance": round(in_tray / len(states), 4) if states else None, "stop": run.stop, "looks": run.looks,
            "failure_reasons": {k: v for k, v in run.reasons.items() if k != "picked"},
            "cell_s": round(sim.time_s() - t_cell, 2), "wall_s": round(time.perf_counter() - t0, 2),
            "cell_s_per_pick": round((sim.time_s() - t_cell) / max(run.picked, 1), 2)}


def _load(url: str, rgb_png: bytes, depth_npy: bytes, cfg: ServeBenchConfig, say: Say) -> dict:
    import httpx

    lat: list[tuple[int, float]] = []
    errors: list[str] = []
    lock = threading.Lock()
    counter = iter(range(cfg.requests))
    rss: dict[str, float] = {}

    def worker() -> None:
        with httpx.Client(base_url=url, timeout=60.0) as client:
            while True:
                with lock:
                    i = next(counter, None)
                    if i == cfg.warmup:
                        rss["after_warmup"] = rss_mb()
                if i is None:
                    return
                t0 = time.perf_counter()
                try:
                    r = client.post("/detect", files={"rgb": ("rgb.png", rgb_png, "image/png"),
                                                      "depth": ("depth.npy", depth_npy, "application/octet-stream")})
                    ok = r.status_code == 200 and r.json().get("code") in (1, 2, 3)
                    why = f"HTTP {r.status_code}" if r.status_code != 200 else "bad reply"
                except httpx.HTTPError as e:
                    ok, why = False, f"{type(e).__name__}"
                with lock:
                    lat.append((i, 1e3 * (time.perf_counter() - t0)))
                    if not ok:
                        errors.append(why)
                    if len(lat) % 100 == 0:
                        say(f"load: {len(lat)}/{cfg.requests} requests")

    rss["start"] = rss_mb()
    t0 = time.perf_counter()
    threads = [threading.Thread(target=worker) for _ in range(cfg.clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    rss["end"] = rss_mb()
    ms = np.array([m for i, m in lat if i >= cfg.warmup])
    return {"requests": len(lat), "clients": cfg.clients, "warmup": cfg.warmup,
            "detect_ms_p50": round(float(np.percentile(ms, 50)), 2), "detect_ms_p99": round(float(np.percentile(ms, 99)), 2),
            "detect_ms_mean": round(float(ms.mean()), 2), "errors": len(errors),
            "error_kinds": {k: errors.count(k) for k in set(errors)}, "requests_per_s": round(len(lat) / wall, 2),
            "rss_mb_start": round(rss["start"], 1), "rss_mb_after_warmup": round(rss.get("after_warmup", rss["start"]), 1),
            "rss_mb_end": round(rss["end"], 1),
            "rss_growth_mb": round(rss["end"] - rss.get("after_warmup", rss["start"]), 1)}


def _fuzz(url: str, examples: int, say: Say) -> dict:
    import httpx
    import schemathesis
    from hypothesis import HealthCheck, given, settings

    schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
    cases, server_errors, per_op = 0, [], {}
    for result in schema.get_all_operations():
        op = result.ok()
        n = [0]

        @given(op.as_strategy())
        @settings(max_examples=examples, deadline=None, suppress_health_check=list(HealthCheck), database=None,
                  derandomize=True)
        def run(case) -> None:
            n[0] += 1
            r = case.call(base_url=url, timeout=60)
            if r.status_code >= 500:
                server_errors.append(f"{case.method} {case.path}: {r.status_code}")

        run()
        cases += n[0]
        per_op[f"{op.method.upper()} {op.path}"] = n[0]
        say(f"fuzz: {op.method.upper()} {op.path}: {n[0]} cases")
    alive = httpx.get(f"{url}/health", timeout=10).status_code == 200
    return {"cases": cases, "server_errors": len(server_errors), "server_error_examples": server_errors[:5],
            "alive": alive, "per_operation": per_op}


def bench_serve(cell_cfg, cfg: ServeBenchConfig, run_dir: Path, say: Say = lambda _m: None) -> dict:
    """Run the serve bench (module docstring) on the simulated cell of ``cell_cfg`` (camera models set)."""
    from binpick.service.replay import replay_snapshots
    from binpick.service.server import ServeOptions, start_service
    from binpick.service.sim_twin import Recording, replay_perception, sim_service
    from binpick.service.snapshots import snapshot_folders

    cell_cfg = dataclasses.replace(cell_cfg, parts=cfg.parts, n_parts=cfg.twin_parts, seed=cfg.seed)
    svc, cell, sim = sim_service("binpick", cell_cfg, [], recording=Recording(run_dir, True, 1000), say=say)
    running = start_service(svc, ServeOptions(http_port=0, robot_port=0, twin_port=0), twin_cell=cell)
    try:
        say(f"twin: emptying a {cfg.twin_parts}-part bin through the robot socket")
        twin = _twin(running, sim, lambda m: None)
        say(f"twin: {twin['picked_reported']}/{twin['attempts']} picked, {twin['delivered']}/{twin['parts']} delivered")
        folders = snapshot_folders(run_dir / "snapshots")
        first = folders[0]
        replay = replay_snapshots(folders[:cfg.replay_cycles],
                                  replay_perception("binpick", cell_cfg, [], say), lambda m: None)
        say(f"replay: {replay['unchanged']}/{replay['cycles']} cycles reproduced")
        load = _load(running.url, (first / "rgb.png").read_bytes(), (first / "depth.npy").read_bytes(), cfg, say)
        fuzz = _fuzz(running.url, cfg.fuzz_examples, say)
    finally:
        running.stop()
    perception = [c["ms"] for c in replay["per_cycle"]]
    return {"recipe": "binpick", "config": dataclasses.asdict(cfg), "cell": cell_cfg.to_dict(),
            **{k: load[k] for k in ("detect_ms_p50", "detect_ms_p99", "errors", "rss_growth_mb")},
            "load": load, "fuzz": fuzz, "twin": twin,
            "replay": {k: v for k, v in replay.items() if k != "per_cycle"} | {
                "perception_ms_median": round(statistics.median(perception), 2) if perception else None},
            "run_dir": str(run_dir)}
