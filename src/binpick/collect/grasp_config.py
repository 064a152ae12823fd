"""What seed 003's self-supervised grasp collection does (§III-B): its config and camera."""

from __future__ import annotations

from dataclasses import dataclass, field

from binpick.collect.records import check_lights
from binpick.control.jaw_grasp import JawGraspConfig
from binpick.errors import ConfigError

__all__ = ["CAMERA", "GraspAttemptConfig"]

CAMERA = "overhead"
"""The camera the grasps are chosen in: the fixed RGB-D one over the bin."""


@dataclass(frozen=True)
class GraspAttemptConfig:
    """What the collection does.

    Attributes:
        n_attempts: grasp attempts to label (the paper's robot: tens of thousands; here thousands).
        attempts_per_scene: attempts from each settled bin (each from the same state; with a stager).
        n_parts: parts per bin, drawn per scene (inclusive; with a stager).
        min_visible_fraction: a part is tried only if at least this much of it is seen (with labels).
        margin_px: grasp pixels at least this far inside the contour.
        patch_px: side of the stored patch (overhead pixels; about 1 mm each at the bin).
        lights: cycled over the scenes (with a stager: its light presets, checked when capturing).
        grasp: heights, speeds, the lift and the wait before the grip check.
        seed: every draw derives from it.
    """

    n_attempts: int = 3000
    attempts_per_scene: int = 25
    n_parts: tuple[int, int] = (3, 10)
    min_visible_fraction: float = 0.5
    margin_px: int = 1
    patch_px: int = 96
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    grasp: JawGraspConfig = field(default_factory=JawGraspConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.n_attempts < 1 or self.attempts_per_scene < 1 or self.patch_px < 8:
            raise ConfigError(f"n_attempts and attempts_per_scene must be >= 1 and patch_px >= 8, got "
                              f"{self.n_attempts}, {self.attempts_per_scene}, {self.patch_px}")
        lo, hi = self.n_parts
        if not 1 <= lo <= hi <= 30:
            raise ConfigError(f"n_parts must be (low, high) with 1 <= low <= high <= 30, got {self.n_parts}")
        if not 0.0 < self.min_visible_fraction <= 1.0:
            raise ConfigError(f"min_visible_fraction must be in (0, 1], got {self.min_visible_fraction}")
        check_lights(self.lights)
