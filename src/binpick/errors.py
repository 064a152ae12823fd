"""One exception hierarchy for binpick.

Every message names the problem and, where there is one, the fix or the valid
choices, so the CLI can print it as a one-line error. Messages speak in library
words: a fix that is a setting names the config field (``tool.kind=jaw``), one
that is another step names the step ("synthesise the dataset"); neither names a
command-line flag or command.

An error may also carry the fix as data, :attr:`BinpickError.hint`, for a front
end to say how *its* user makes it: a :class:`SettingHint` (a config field, a
suggested value and the configuration it belongs to) or a :class:`StepHint`
(a step of the workflow and its inputs). The CLI turns these into its own flags
and commands.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal, get_args

#: The configuration a setting belongs to: the cell's (:class:`~binpick.cell.sim.config.SimCellConfig`),
#: a recipe's, a training's (``TrainConfig``), a bin capture's, a benchmark's, or the options of a
#: synthesis run or of an annotation import (arguments of those functions).
Scope = Literal["cell", "recipe", "training", "capture", "bench", "synthesis", "annotations"]
SCOPES: tuple[str, ...] = get_args(Scope)

#: Steps of the workflow that an error may send the user to (each makes what the failing call needs):
#: shoot the photo folder, calibrate a camera from checkerboard photos, calibrate an RGB-D camera's
#: colour → depth map, synthesise a dataset, capture labelled bins, train a model.
Step = Literal["photograph", "calibrate_camera", "calibrate_color_depth", "synthesise", "capture_bins", "train"]
STEPS: tuple[str, ...] = get_args(Step)


@dataclass(frozen=True)
class SettingHint:
    """The fix is a setting: ``key=value`` of the ``scope`` configuration.

    Attributes:
        key: the dotted config field, e.g. ``"tool.kind"`` or ``"cameras.overhead.depth_size_px"``.
        value: the suggested value as ``key=value`` text takes it, e.g. ``"jaw"`` or ``"512,424"``.
        scope: the configuration the field belongs to (:data:`Scope`).
    """

    key: str
    value: str
    scope: Scope = "cell"


@dataclass(frozen=True)
class StepHint:
    """The fix is another step of the workflow, e.g. synthesising the dataset first.

    Attributes:
        step: which (:data:`Step`).
        inputs: ``(name, value)`` pairs the step should be given, in library words, e.g.
            ``(("out", "/data/set"), ("level", "2"))``: ``out`` the folder or file it makes, ``photos``
            the photo folder, ``camera``, ``kind`` (a model kind), ``level`` (a synthesis level).
    """

    step: Step
    inputs: tuple[tuple[str, str], ...] = ()


Hint = SettingHint | StepHint


class BinpickError(Exception):
    """Base class of every error binpick raises on purpose.

    ``setting=(key, value)`` (with ``scope``, default the cell's configuration) or ``step=...`` (with
    ``inputs``) attach the fix as :attr:`hint`; the message itself must still name it in plain words.
    """

    hint: Hint | None = None

    def __init__(self, *args: object, setting: tuple[str, str] | None = None, scope: Scope = "cell",
                 step: Step | None = None, inputs: Mapping[str, object] | None = None) -> None:
        super().__init__(*args)
        if setting is not None and step is not None:
            raise TypeError("an error's hint is a setting or a step, not both")
        if setting is not None:
            if scope not in SCOPES:
                raise TypeError(f"unknown setting scope {scope!r}; valid: {', '.join(SCOPES)}")
            self.hint = SettingHint(str(setting[0]), str(setting[1]), scope)
        elif step is not None:
            if step not in STEPS:
                raise TypeError(f"unknown step {step!r}; valid: {', '.join(STEPS)}")
            self.hint = StepHint(step, tuple((str(k), str(v)) for k, v in (inputs or {}).items()))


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


class ProtectiveStopError(CellError):
    """The robot stopped on a protective stop during a move; it must be recovered (and homed) before it moves
    again."""


class ImageError(BinpickError):
    """An input image is unreadable or unusable (wrong size, channels, empty mask…)."""


class DatasetError(BinpickError):
    """A dataset or photo folder is missing pieces or inconsistent."""


class CalibrationError(BinpickError):
    """A calibration is missing, failed, or does not fit the images."""
