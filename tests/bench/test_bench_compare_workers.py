"""The comparison's bins as tasks: one worker (serially, no Ray) and two Ray workers give the same metrics,
timings aside; more than one worker without Ray is a one-line error naming the extra."""

import sys

import pytest

pytest.importorskip("mujoco")

from binpick.bench.compare import CompareConfig, run_compare  # noqa: E402
from binpick.errors import ConfigError  # noqa: E402
from binpick.parallel import Scale, map_tasks  # noqa: E402
from binpick.wiring.camera_models import CameraModelsConfig  # noqa: E402

TIMING = ("wall", "seconds", "_ms", "onboarding", "inference_s", "build_s", "first_level_s", "s_per_pick",
          "perception", "cached")


def without_timings(o):
    if isinstance(o, dict):
        return {k: without_timings(v) for k, v in o.items() if not any(t in k for t in TIMING)}
    if isinstance(o, list):
        return [without_timings(v) for v in o]
    return o


def _square(x: int) -> int:
    return x * x


def test_map_tasks_keeps_the_task_order_and_needs_ray_for_workers(monkeypatch):
    assert map_tasks(_square, [3, 1, 2]) == [9, 1, 4]
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
    with pytest.raises(ConfigError, match=r"pip install 'binpick\[ray\]'"):
        map_tasks(_square, [1, 2], Scale(workers=2))
    with pytest.raises(ConfigError, match="at least 1"):
        Scale(workers=0)


def test_one_and_two_workers_give_the_same_comparison(tmp_path, monkeypatch):
    pytest.importorskip("ray")
    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("MUJOCO_GL", "egl")
    cfg = CompareConfig(recipes=("binpick",), suction_parts=("cube",), random_meshes=1, n_parts=3, bins_per_part=1,
                        mixture_bins=1, cameras=CameraModelsConfig(models="truth"), contamination=False)
    done = []
    one = run_compare(cfg, tmp_path, scale=Scale(1))
    two = run_compare(cfg, tmp_path, scale=Scale(2), say=done.append)
    assert any("3/3 bins done" in m for m in done)  # progress from the workers' tasks
    a, b = without_timings(one), without_timings(two)
    assert a == b
    assert a["recipes"]["binpick"]["all"]["attempts"] > 0
