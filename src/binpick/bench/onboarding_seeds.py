"""One onboarding is one draw: a bench repeated over K onboardings, each figure as mean, min and max.

:func:`reseeded` gives the bench configuration of onboarding ``k``: every ``seed`` inside its onboarding
configuration (captures, synthesis, training) moved by ``k`` strides, the scenes it is measured on left as
they are. :func:`over_onboardings` folds the K results into one: every number as the mean over the runs
(so the bench's own tables read the means), plus ``over_onboardings`` with each number's mean, min and
max, and Wilson 95 % intervals on the success rates whose counts the results carry.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

__all__ = ["SEED_STRIDE", "reseeded", "wilson_interval", "spread", "success_intervals", "over_onboardings",
           "spread_table"]

SEED_STRIDE = 1000
"""Onboarding ``k`` draws from ``seed + SEED_STRIDE * k`` (far from the neighbouring seeds a config uses)."""


def _moved(obj: Any, offset: int) -> Any:
    """``obj`` (a dataclass) with every int field named ``seed``, at any depth, moved by ``offset``."""
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        return obj
    changes = {}
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        v = getattr(obj, f.name)
        if f.name == "seed" and isinstance(v, int) and not isinstance(v, bool):
            changes[f.name] = v + offset
        elif dataclasses.is_dataclass(v):
            changes[f.name] = _moved(v, offset)
    return dataclasses.replace(obj, **changes) if changes else obj


def reseeded(cfg: Any, k: int) -> Any:
    """The bench configuration ``cfg`` for onboarding ``k`` (0: ``cfg`` itself): every ``seed`` under its
    ``onboarding`` and its ``recipe.onboarding`` moved by ``k * SEED_STRIDE``."""
    if k == 0:
        return cfg
    offset = k * SEED_STRIDE
    out = cfg
    if dataclasses.is_dataclass(getattr(cfg, "onboarding", None)):
        out = dataclasses.replace(out, onboarding=_moved(cfg.onboarding, offset))
    recipe = getattr(cfg, "recipe", None)
    if dataclasses.is_dataclass(getattr(recipe, "onboarding", None)):
        out = dataclasses.replace(out, recipe=dataclasses.replace(recipe, onboarding=_moved(recipe.onboarding, offset)))
    return out


def wilson_interval(successes: float, n: float, z: float = 1.959964) -> tuple[float, float] | None:
    """The Wilson score interval (95 % by default) of ``successes`` out of ``n``; None for ``n`` = 0."""
    if n <= 0:
        return None
    p = successes / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, centre - half), min(1.0, centre + half)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def spread(values: Sequence[Any]) -> Any:
    """Over the runs' values at one place of the results: numbers → ``{mean, min, max}``; dicts → the same
    per key they all hold; anything else (lists, text, None) → None."""
    if values and all(_number(v) for v in values):
        vals = [float(v) for v in values]
        return {"mean": sum(vals) / len(vals), "min": min(vals), "max": max(vals)}
    if values and all(isinstance(v, dict) for v in values):
        keys = [k for k in values[0] if all(k in v for v in values[1:])]
        out = {k: spread([v[k] for v in values]) for k in keys}
        return {k: v for k, v in out.items() if v is not None} or None
    return None


def _mean_tree(values: Sequence[Any]) -> Any:
    """The first run's value with every number that all runs hold replaced by the mean over them."""
    first = values[0]
    if all(_number(v) for v in values):
        return sum(float(v) for v in values) / len(values)
    if isinstance(first, dict) and all(isinstance(v, dict) for v in values):
        return {k: _mean_tree([v[k] for v in values]) if all(k in v for v in values) else first[k] for k in first}
    return first


_COUNTS = ("attempts", "in_scope_attempts", "trials", "n")


def success_intervals(results: Sequence[dict], path: str = "") -> dict[str, dict]:
    """Wilson 95 % intervals of every success rate the results carry with its count, pooled over the runs:
    a dict holding ``success_rate`` and one of ``attempts``, ``in_scope_attempts``, ``trials``, ``n``, and
    sibling pairs ``success_<what>`` / ``trials_<what>``. Keyed by the rate's dotted path."""
    out: dict[str, dict] = {}
    if not results or not all(isinstance(r, dict) for r in results):
        return out
    first = results[0]

    def add(name: str, rates: list, counts: list) -> None:
        if all(_number(r) for r in rates) and all(_number(c) for c in counts):
            wins = sum(round(float(r) * float(c)) for r, c in zip(rates, counts))
            n = sum(int(c) for c in counts)
            ci = wilson_interval(wins, n)
            if ci is not None:
                out[name] = {"successes": wins, "n": n, "rate": wins / n, "wilson95": list(ci)}

    if "success_rate" in first:
        count = next((c for c in _COUNTS if all(c in r for r in results)), None)
        if count is not None:
            add(f"{path}success_rate", [r["success_rate"] for r in results], [r[count] for r in results])
    for key in first:
        if key.startswith("success_") and f"trials_{key[8:]}" in first:
            add(f"{path}{key}", [r.get(key) for r in results], [r.get(f"trials_{key[8:]}") for r in results])
        if isinstance(first[key], dict) and all(isinstance(r.get(key), dict) for r in results):
            out.update(success_intervals([r[key] for r in results], f"{path}{key}."))
    return out


def over_onboardings(results: Sequence[dict], files: Sequence[str] = ()) -> dict:
    """K bench results (one per onboarding) as one: the means in the bench's own shape, plus
    ``over_onboardings``: ``runs``, ``spread`` (mean, min, max of every number), ``success`` (Wilson 95 %
    intervals) and the runs' ``files``."""
    if not results:
        raise ValueError("over_onboardings needs at least one result")
    out = _mean_tree(list(results))
    out["over_onboardings"] = {"runs": len(results), "spread": spread(list(results)) or {},
                               "success": success_intervals(list(results)), "files": list(files)}
    return out


def _flat(tree: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(tree, dict) and not {"mean", "min", "max"} <= set(tree):
        out: dict[str, Any] = {}
        for k, v in tree.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: tree}


def spread_table(result: dict, paper: dict | None = None) -> str:
    """Markdown: every figure the paper gives (or, without one, every success rate) as mean ± half the
    range over the onboardings, with min, max and the Wilson interval where there is one."""
    over = result.get("over_onboardings", {})
    spread_flat = _flat(over.get("spread", {}))
    success = over.get("success", {})
    wanted = [k for k in _flat(paper or {}) if k in spread_flat] if paper else list(success)
    lines = [f"### Over {over.get('runs', 1)} onboardings", "",
             "| figure | paper | mean ± spread | min | max | Wilson 95 % |", "|---|---|---|---|---|---|"]
    paper_flat = _flat(paper or {})
    for key in wanted:
        s = spread_flat.get(key)
        if not isinstance(s, dict):
            continue
        ci = success.get(key, {}).get("wilson95")
        lines.append(f"| {key} | {paper_flat.get(key, '–')} | {s['mean']:.4g} ± {(s['max'] - s['min']) / 2:.2g} | "
                     f"{s['min']:.4g} | {s['max']:.4g} | {'–' if ci is None else f'{ci[0]:.3f}–{ci[1]:.3f}'} |")
    for key in (k for k in success if k not in wanted):
        ci = success[key]["wilson95"]
        lines.append(f"| {key} | – | {success[key]['rate']:.4g} (pooled, n = {success[key]['n']}) | – | – | "
                     f"{ci[0]:.3f}–{ci[1]:.3f} |")
    return "\n".join(lines) + "\n"
