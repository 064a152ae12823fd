"""A cell driven from one thread, whoever calls it.

Renderers and many hardware SDKs bind their context to the thread that made it (the simulated cell's EGL
context fails with ``EGL_BAD_ACCESS`` when another thread renders). ``OneThread(cell)`` answers every
:class:`~binpick.cell.interface.Cell` member by running it on a single worker thread of its own and
waiting for the result, so the service's socket and HTTP threads may all use one cell. Calls are
serialised in arrival order; an exception comes back to the caller as raised.
"""

from __future__ import annotations

import functools
import inspect
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

from binpick.cell.interface import Cell
from binpick.cell.protocol_only import CELL_MEMBERS

__all__ = ["OneThread"]


class OneThread:
    """Wraps a :class:`Cell`; every protocol member runs on one worker thread (module docstring)."""

    def __init__(self, cell: Cell) -> None:
        self._cell = cell
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cell")
        self._worker: threading.Thread | None = None

    @classmethod
    def made(cls, factory: Callable[[], Cell]) -> tuple[OneThread, Cell]:
        """``(OneThread(cell), cell)`` with the cell made on the worker thread itself (a renderer's context is
        then bound to it from the start)."""
        self = cls.__new__(cls)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="cell")
        self._worker = None
        self._cell = self._run(factory)  # type: ignore[assignment]
        return self, self._cell

    def _run(self, fn: Callable[[], object]) -> object:
        if threading.current_thread() is self._worker:  # a member calling another: already on the worker
            return fn()

        def on_worker():
            self._worker = threading.current_thread()
            return fn()

        return self._pool.submit(on_worker).result()

    def close(self) -> None:
        self._pool.shutdown(wait=True)

    def __repr__(self) -> str:
        return f"OneThread({self._cell!r})"


def _install() -> None:
    for name in CELL_MEMBERS:
        declared = inspect.getattr_static(Cell, name, None)
        if inspect.isfunction(declared):
            def method(self: OneThread, *args, _name=name, **kwargs):
                return self._run(lambda: getattr(self._cell, _name)(*args, **kwargs))

            setattr(OneThread, name, functools.wraps(declared)(method))
        else:
            setattr(OneThread, name, property(lambda self, _name=name: self._run(lambda: getattr(self._cell, _name))))


_install()
