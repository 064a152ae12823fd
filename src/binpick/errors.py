"""One exception hierarchy for binpick.

Every message names the problem and, where there is one, the fix or the valid
choices, so the CLI can print it as a one-line error.
"""

from __future__ import annotations

from collections.abc import Iterable


class BinpickError(Exception):
    """Base class of every error binpick raises on purpose."""


class ConfigError(BinpickError):
    """A configuration value is invalid."""


class UnknownNameError(ConfigError):
    """A name (part, camera, light preset, policy…) is not one of the valid choices."""

    def __init__(self, kind: str, name: str, choices: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.choices = sorted(choices)
        super().__init__(
            f"unknown {kind} {name!r}; valid {kind}s: {', '.join(self.choices)}"
        )


class MeshError(BinpickError):
    """A part mesh cannot be read or is unusable (not watertight, empty…)."""


class CellError(BinpickError):
    """The cell (simulated or real) could not do what was asked."""


class WorkspaceViolationError(CellError):
    """A commanded motion would take the tool outside the workspace limits."""


class UnreachableError(CellError):
    """No collision-free joint configuration reaches the requested tool pose."""


class ImageError(BinpickError):
    """An input image is unreadable or unusable (wrong size, channels, empty mask…)."""


class DatasetError(BinpickError):
    """A dataset or photo folder is missing pieces or inconsistent."""


class CalibrationError(BinpickError):
    """A calibration is missing, failed, or does not fit the images."""
