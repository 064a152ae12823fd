"""How a seed recipe's bench is run and written: once, or once per onboarding (``--onboarding-seeds K``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from binpick.cli.common import console, results

__all__ = ["write_bench", "read_json"]


def write_bench(json_out: Path, cfg, onboarding_seeds: int, paper: dict | None, tables,
                run: Callable[[object, Path], dict]) -> None:
    """``run(config, partial_path)`` once, or once per onboarding (``--onboarding-seeds K``: onboarding ``k``
    draws its seeds ``k`` strides on, and its result is kept as ``<json>.onboarding<k>.json``, so a stopped
    series resumes with the next); then the JSON (the means, and ``over_onboardings``), markdown and page."""
    import json

    from binpick.atomic_io import write_bytes_atomic, write_json_atomic
    from binpick.bench.onboarding_seeds import over_onboardings, reseeded, spread_table
    from binpick.errors import ConfigError

    if onboarding_seeds < 1:
        raise ConfigError(f"onboarding seeds must be at least 1, got {onboarding_seeds}", setting=(
            "onboarding_seeds", "3"), scope="bench")
    partial = json_out.with_name(json_out.stem + ".partial.json")
    if onboarding_seeds == 1:
        result = run(cfg, partial)
    else:
        runs, files = [], []
        for k in range(onboarding_seeds):
            cfg_k = reseeded(cfg, k)
            path = json_out.with_name(f"{json_out.stem}.onboarding{k}.json")
            want = json.loads(json.dumps(dataclasses.asdict(cfg_k), default=str))
            prior = read_json(path)
            if prior is not None and json.loads(json.dumps(prior.get("config"), default=str)) == want:
                console.print(f"[cyan]onboarding {k + 1}/{onboarding_seeds}: kept from {path}")
                runs.append(prior)
            else:
                console.print(f"[cyan]onboarding {k + 1}/{onboarding_seeds}: its seeds moved by {k} strides")
                runs.append(run(cfg_k, partial))
                write_json_atomic(path, runs[-1])
            files.append(str(path))
        result = over_onboardings(runs, files)
        result["seconds"] = sum(float(r.get("seconds", 0.0)) for r in runs)
    write_json_atomic(json_out, result)
    partial.unlink(missing_ok=True)
    md, report = tables.write_bench_report(result, json_out.parent)
    text = tables.markdown_tables(result)
    if onboarding_seeds > 1:
        extra = spread_table(result, paper)
        write_bytes_atomic(Path(md), (Path(md).read_text() + "\n" + extra).encode())
        text += "\n" + extra
    results.print(text)
    results.print(f"{result['seconds']:.0f} s → {json_out}, {md}, {report}")


def read_json(path: Path) -> dict | None:
    import json

    try:
        return json.loads(path.read_text()) if path.exists() else None
    except (OSError, ValueError):
        return None
