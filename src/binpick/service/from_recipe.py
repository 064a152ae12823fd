"""A recipe's pipeline → what the service runs: its perception, its camera and its empty-bin judge.

The service serves recipes that see from one camera with the arm out of the way and need no robot motion
to refine a candidate (the robot program moves the arm; the service never does): a sense stage that looks
then perceives, and no refine stage that moves the robot (a refine stage saying ``moves_robot = False``,
a check of the plan, is left to the robot program's own planning).
"""

from __future__ import annotations

import dataclasses

from binpick.errors import ConfigError
from binpick.pipeline.pipeline import Pipeline
from binpick.pipeline.stages import Perceive
from binpick.service.vision import EmptyJudge, ServiceConfig
from binpick.stages.empty_bin import EmptyBinCheck
from binpick.stages.looks import LookThenPerceive

__all__ = ["service_parts"]


def service_parts(pipeline: Pipeline, cfg: ServiceConfig) -> tuple[Perceive, EmptyJudge | None, ServiceConfig]:
    """``(perceive, empty judge, cfg with the recipe's camera)``; ConfigError for a recipe that must move
    the robot to see."""
    sense = pipeline.sense
    movers = [r for r in pipeline.refine if getattr(r, "moves_robot", True)]
    if not isinstance(sense, LookThenPerceive) or movers:
        why = "its candidates are refined by looks the robot is moved for" if movers else \
            "its sense stage moves the robot"
        raise ConfigError(f"recipe {pipeline.name!r} cannot be served: {why}; the service serves recipes that "
                          "see from a fixed camera (binpick, unet-watershed, selfsup-grasp)")
    camera = sense.look_stage.cameras[0]
    empty = None
    if isinstance(pipeline.empty, EmptyBinCheck):
        empty = EmptyJudge(pipeline.empty.references, pipeline.empty.bin, pipeline.empty.cfg)
    return sense.perceive_stage, empty, dataclasses.replace(cfg, camera=camera)
