"""Importing an optional extra's package, with the install command in the error when it is missing."""

from __future__ import annotations

import importlib
from types import ModuleType

from binpick.errors import ConfigError

__all__ = ["import_extra"]


def import_extra(module: str, extra: str, what: str) -> ModuleType:
    """``import module``; ConfigError naming ``pip install 'binpick[extra]'`` when it is not installed.

    Args:
        module: the module to import, e.g. ``rtde_control``.
        extra: binpick's optional extra that installs it, e.g. ``ur``.
        what: what needs it, for the message, e.g. ``the UR robot driver``.
    """
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ConfigError(f"{what} needs the {module} package, which is not installed ({e}); install it with "
                          f"pip install 'binpick[{extra}]'") from None
