"""Independent tasks run serially, on a local Ray cluster (``workers`` > 1), or on an existing one
(``ray_address``). Ray is an optional extra (``binpick[ray]``); without it, or with one worker, the same
function runs every task in this process, in order.

Results come back in task order whatever finished first, so a caller that draws its seeds per task (not
per worker) gets the same results for 1 and N workers. Each task's function must be importable by name
(a module-level function) with picklable arguments; a worker process keeps its imports and caches
between tasks.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from binpick.errors import ConfigError

__all__ = ["Scale", "map_tasks", "cluster"]

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Scale:
    """Where tasks run: ``workers`` processes on a local Ray cluster (1: serially here), or the cluster at
    ``ray_address`` (``auto``, or ``ray://host:10001``)."""

    workers: int = 1
    ray_address: str | None = None

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ConfigError(f"workers must be at least 1, got {self.workers}")

    @property
    def distributed(self) -> bool:
        return self.workers > 1 or self.ray_address is not None


def _ray():
    try:
        import ray
    except ImportError:
        raise ConfigError("more than one worker, or a Ray address, needs Ray: pip install 'binpick[ray]' (or run "
                          "with one worker)") from None
    return ray


_ENV_KEYS = ("BINPICK_CACHE", "MUJOCO_GL", "PYOPENGL_PLATFORM")


def _start(ray, scale: Scale) -> None:
    env = {k: os.environ[k] for k in _ENV_KEYS if k in os.environ} | {"OMP_NUM_THREADS": "1"}
    kwargs: dict[str, Any] = {"runtime_env": {"env_vars": env}, "log_to_driver": False, "include_dashboard": False}
    if scale.ray_address is not None:
        ray.init(address=scale.ray_address, **kwargs)
    else:
        ray.init(num_cpus=scale.workers, **kwargs)


@contextmanager
def cluster(scale: Scale) -> Iterator[None]:
    """Within the block, Ray stays up (started, or joined, once) for every :func:`map_tasks` of ``scale``;
    nothing happens for one worker."""
    if not scale.distributed:
        yield
        return
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        _start(ray, scale)
    try:
        yield
    finally:
        if started:
            ray.shutdown()


def map_tasks(fn: Callable[[T], R], tasks: Sequence[T], scale: Scale = Scale(),
              on_done: Callable[[int, int], None] = lambda _d, _n: None) -> list[R]:
    """``[fn(t) for t in tasks]``, spread over ``scale`` (see the module docstring).

    Args:
        fn: a module-level function of one task.
        tasks: the tasks, each carrying its own seed.
        scale: where to run them.
        on_done: called with ``(finished, total)`` as tasks finish (progress).
    """
    tasks = list(tasks)
    if not scale.distributed or len(tasks) <= 1 and scale.ray_address is None:
        out = []
        for i, t in enumerate(tasks):
            out.append(fn(t))
            on_done(i + 1, len(tasks))
        return out
    ray = _ray()
    started = not ray.is_initialized()
    if started:
        _start(ray, scale)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        refs = [remote.remote(t) for t in tasks]
        index = {ref: i for i, ref in enumerate(refs)}
        results: list[Any] = [None] * len(refs)
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                results[index[ref]] = ray.get(ref)
            on_done(len(refs) - len(pending), len(refs))
        return results
    finally:
        if started:
            ray.shutdown()
