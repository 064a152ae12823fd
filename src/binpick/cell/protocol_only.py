"""A cell seen through the :class:`~binpick.cell.interface.Cell` protocol and nothing else.

``ProtocolOnly(SimCell(...))`` answers exactly the members that ``Cell`` declares
(its properties and methods, read from the Protocol class itself, so the wrapper
follows the protocol when it changes) by forwarding them to the wrapped cell;
any other attribute (``.config``, ``.model``, ``.part_states``, …) raises an
AttributeError that names it and lists what the protocol offers. Running a recipe
on the wrapper proves it needs nothing a real cell would not give it.
"""

from __future__ import annotations

import functools
import inspect
import typing
from collections.abc import Callable

from binpick.cell.interface import Cell

__all__ = ["ProtocolOnly", "protocol_members"]


def protocol_members(protocol: type) -> tuple[str, ...]:
    """The member names a runtime-checkable Protocol declares (its bases' included), sorted.

    The same set ``isinstance(x, protocol)`` checks: ``__protocol_attrs__`` (Python 3.12+),
    else typing's own collection of the protocol's attributes.
    """
    attrs = getattr(protocol, "__protocol_attrs__", None)
    if attrs is None:
        attrs = typing._get_protocol_attrs(protocol)  # type: ignore[attr-defined]  # Python < 3.12
    return tuple(sorted(attrs))


CELL_MEMBERS: tuple[str, ...] = protocol_members(Cell)


class ProtocolOnly:
    """Wraps a :class:`Cell`, exposing only the ``Cell`` protocol's members (see the module docstring).

    Args:
        cell: any object satisfying ``isinstance(cell, Cell)``.
    """

    __slots__ = ("_cell",)

    def __init__(self, cell: Cell) -> None:
        if not isinstance(cell, Cell):
            missing = [m for m in CELL_MEMBERS if not hasattr(cell, m)]
            raise TypeError(f"{type(cell).__name__} is not a Cell (missing: {', '.join(missing)})")
        object.__setattr__(self, "_cell", cell)

    def __getattr__(self, name: str) -> typing.NoReturn:
        # Only called when ordinary lookup fails: the name is not a protocol member.
        if name == "_cell":  # not set yet (a failed __init__, unpickling): no recursion
            raise AttributeError(name)
        raise AttributeError(
            f"ProtocolOnly({type(self._cell).__name__}) has no attribute {name!r}: only the Cell protocol is "
            f"available ({', '.join(CELL_MEMBERS)})"
        )

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"cannot set {name!r}: ProtocolOnly is a read-only view of the Cell protocol")

    def __dir__(self) -> list[str]:
        return list(CELL_MEMBERS)

    def __repr__(self) -> str:
        return f"ProtocolOnly({self._cell!r})"


def _forward_property(name: str, declared: object) -> property:
    def get(self: ProtocolOnly) -> object:
        return getattr(self._cell, name)

    doc = declared.__doc__ if isinstance(declared, property) else None
    return property(get, doc=doc or f"The wrapped cell's ``{name}``.")


def _forward_method(name: str, declared: Callable[..., object]) -> Callable[..., object]:
    @functools.wraps(declared)
    def call(self: ProtocolOnly, *args: object, **kwargs: object) -> object:
        return getattr(self._cell, name)(*args, **kwargs)

    return call


def _install_members(cls: type, protocol: type, members: tuple[str, ...]) -> None:
    """Define each protocol member on ``cls`` as a forwarder (statically, so that
    ``isinstance`` finds it whether it looks members up with ``hasattr`` or ``getattr_static``)."""
    for name in members:
        try:
            declared = inspect.getattr_static(protocol, name)
        except AttributeError:  # a bare annotation (``x: int``): a data member
            declared = None
        if isinstance(declared, (staticmethod, classmethod)):
            declared = declared.__func__
        if inspect.isfunction(declared):
            setattr(cls, name, _forward_method(name, declared))
        else:
            setattr(cls, name, _forward_property(name, declared))


_install_members(ProtocolOnly, Cell, CELL_MEMBERS)
