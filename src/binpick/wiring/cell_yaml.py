"""A ``cell.yaml`` (:mod:`binpick.cell.cell_file`) applied to the simulated cell: the same file moves a
set-up between the simulator and hardware.

The simulated cell takes the file's parts, its tool (kind and sizes) and its cameras' calibration files
(it then reports those models, as hardware would). Drivers other than ``sim`` belong to hardware adapters;
the simulated cell refuses them with the list of what it runs.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from binpick.cell.cell_file import CellFile, load_cell_file
from binpick.cell.sim.config import SimCellConfig, ToolGeometry
from binpick.errors import ConfigError, UnknownNameError

__all__ = ["SIM_DRIVERS", "is_cell_file", "apply_cell_file"]

SIM_DRIVERS = ("sim",)
log = logging.getLogger(__name__)


def is_cell_file(text: str) -> bool:
    """Whether a ``--cell`` value names a cell file (``*.yaml``/``*.yml``) rather than a ``key=value``."""
    return "=" not in text and text.lower().endswith((".yaml", ".yml"))


def _tool(cf: CellFile, tool: ToolGeometry) -> ToolGeometry:
    fields = {f.name for f in dataclasses.fields(ToolGeometry)}
    unknown = sorted(set(cf.tool) - fields)
    if unknown:
        raise UnknownNameError(f"tool key in {cf.path}", unknown[0], sorted(fields))
    try:
        return dataclasses.replace(tool, **{k: (v if k == "kind" else float(v)) for k, v in cf.tool.items()})
    except (TypeError, ValueError) as e:
        raise ConfigError(f"cell file {cf.path}: tool {e}; sizes are numbers in metres") from None


def apply_cell_file(cfg: SimCellConfig, path: str | Path, parts_given: bool = False) -> SimCellConfig:
    """``cfg`` with the parts (unless ``parts_given`` on the command line), tool and camera calibration of
    the cell file at ``path``."""
    cf = load_cell_file(path)
    for entry in cf.cameras:
        if entry.driver not in SIM_DRIVERS:
            raise UnknownNameError(f"driver of camera {entry.name} in the simulated cell", entry.driver, SIM_DRIVERS)
    if cf.robot.driver not in SIM_DRIVERS:
        raise UnknownNameError("robot driver in the simulated cell", cf.robot.driver, SIM_DRIVERS)
    if cf.robot.workspace_lo_m is not None or cf.robot.home_joints_rad is not None:
        log.warning("%s: robot.workspace and robot.home_joints_rad are for hardware drivers; the simulated cell "
                    "keeps its own limits and home pose", cf.path)
    changes: dict[str, object] = {}
    if cf.parts and not parts_given:
        changes["parts"] = cf.parts
    if cf.tool:
        changes["tool"] = _tool(cf, cfg.tool)
    if any(c.intrinsics or c.pose for c in cf.cameras):
        changes["calibration"] = str(cf.path)
    return dataclasses.replace(cfg, **changes)
