"""A photo session's settings (:class:`PhotoSessionConfig`) and the names of what they ask for.

The session (:mod:`binpick.cell.sim.photo_session`) shoots, per camera, backgrounds under
:func:`background_light_names`, the target parts, the interferents (:func:`interferent_part_names` and
up to :data:`MAX_CLUTTER` clutter objects) and the calibration board's views.
"""

from __future__ import annotations

from dataclasses import dataclass

from binpick.cell.sim.config import LIGHT_PRESETS
from binpick.errors import ConfigError, UnknownNameError

__all__ = ["MAX_CLUTTER", "PhotoSessionConfig", "background_light_names", "interferent_part_names"]

MAX_CLUTTER = 3  # the contaminated cell always draws at least three foreign objects


@dataclass(frozen=True)
class PhotoSessionConfig:
    """What to shoot: lights, parts, counts of board views, backgrounds, interferents and part poses, the
    wrist photos' height (metres) and the seed."""

    lights: tuple[str, ...] = ("strong", "weak")  # backgrounds and part photos (datasets A and B)
    parts: tuple[str, ...] = ("bracket",)
    board_views: int = 24
    wrist_height_m: float = 0.30  # tool above the grasp height for wrist photos (seed 000 §4.3.1)
    seed: int = 0
    backgrounds: int = 8  # backgrounds per camera, requested lights included (seed 000 datasets C, D)
    interferent_parts: int = 2  # other built-in parts photographed as interferents
    clutter: int = 3  # procedural clutter objects photographed as interferents (at most 3)
    part_poses: int = 3  # photos per part: lying flat, then dropped in seeded random orientations
    wrist_positions: int = 5  # wrist backgrounds per light: over the bin centre, then towards its corners

    def __post_init__(self) -> None:
        if not self.lights:
            raise ConfigError("at least one light preset is needed for the photos (e.g. strong)")
        for light in self.lights:
            if light not in LIGHT_PRESETS:
                raise UnknownNameError("light preset", light, LIGHT_PRESETS)
        for name in ("backgrounds", "interferent_parts", "clutter"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"photo session {name} must be a count >= 0, got {v!r}")
        if self.clutter > MAX_CLUTTER:
            raise ConfigError(f"photo session clutter must be at most {MAX_CLUTTER}, got {self.clutter}")


def background_light_names(cfg: PhotoSessionConfig) -> tuple[str, ...]:
    """Background names per camera: the requested lights, the other presets, then ``varied_NN``."""
    named = list(dict.fromkeys((*cfg.lights, *LIGHT_PRESETS)))[: max(cfg.backgrounds, len(cfg.lights))]
    extra = max(0, cfg.backgrounds - len(named))
    return (*named, *(f"varied_{k:02d}" for k in range(1, extra + 1)))


def interferent_part_names(cfg: PhotoSessionConfig) -> tuple[str, ...]:
    """The built-in parts photographed as interferents: those that are not targets, by name."""
    from binpick.cell.sim.parts.builtin import builtin_part_names

    return tuple(n for n in builtin_part_names() if n not in cfg.parts)[: cfg.interferent_parts]
