"""Recipe-level statistics over a run's per-attempt records (iterations, first-level error, time)."""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["recipe_summary"]


def recipe_summary(result: dict) -> dict:
    """``result`` (from :func:`binpick.control.pick_run.run_episodes`) with recipe statistics added to its
    summary; the config record's dataclasses become plain dicts."""
    recs = result["records"]

    def stat(key: str, fn) -> float | None:
        vals = [r[key] for r in recs if r.get(key) is not None]
        return None if not vals else round(float(fn(vals)), 3)

    extra = {
        "iterations_mean": stat("iterations", np.mean),
        "iterations_max": stat("iterations", np.max),
        "first_level_error_mm_mean": stat("first_level_error_mm", np.mean),
        "cfn_error_mm_mean": stat("cfn_error_mm", np.mean),
        "first_level_s_mean": stat("first_level_s", np.mean),
        "s_per_pick": result["summary"]["wall_s_per_pick"],
        "class_accuracy": stat("class_correct", np.mean),
        "pick_point_error_mm_mean": stat("pick_point_error_mm", np.mean),
        "aligning_iterations_mean": stat("aligning_iterations", np.mean),
        "inference_s_mean": stat("inference_s", np.mean),
    }
    result["summary"].update(extra)
    result.update(extra)
    cfg = result["config"].get("recipe_config")
    if dataclasses.is_dataclass(cfg):
        result["config"]["recipe_config"] = dataclasses.asdict(cfg)
    return result
