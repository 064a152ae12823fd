"""A photo session's interferents: each non-target object alone in the empty bin, under the first light.

The other built-in parts (``interferent_parts``) are dropped and photographed
like a target part; procedural clutter (``clutter_NN``: screws, nuts, clips as
the contaminated cell draws them) is shown one object at a time, resized to
8–28 mm and laid at the bin centre, every other foreign geom and stain parked
out of view.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.photo_config import PhotoSessionConfig, interferent_part_names
from binpick.cell.sim.photo_shots import BACKGROUND_CAMERAS, save_png, shoot_scene, wrist_photo_pose

__all__ = ["clutter_objects", "shoot_interferents"]

_CLUTTER_STREAM = 0x636C7574  # "clut"
_FAR_M = (100.0, 100.0, -100.0)  # where unused clutter geoms go: outside every camera's view


def shoot_interferents(out_dir: Path, cfg: PhotoSessionConfig, base: SimCellConfig,
                       progress: Callable[[str], None]) -> tuple[list[str], dict]:
    """Each non-target object alone in the empty bin, under the first light, like a part photo."""
    light = cfg.lights[0]
    pattern = "{camera}_" + f"{light}.png"
    written, info = [], {}
    for name in interferent_part_names(cfg):
        progress(f"interferent {name}")
        cell = SimCell(dataclasses.replace(base, n_parts=1, parts=(name,), light=light, seed=cfg.seed,
                                           contamination=False))
        cell.place_part(1, cell.config.bin.center_xy_m)
        written += shoot_scene(cell, out_dir / "interferents" / name, pattern, cfg)
        info[name] = {"kind": "part", "part": name, "light": light}
    if cfg.clutter:
        progress("clutter interferents")
        cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light=light, seed=cfg.seed,
                                           contamination=True))
        objects = clutter_objects(cell, cfg)
        cell.home()
        for name, show in objects:
            show()
            written.append(save_png(out_dir / "interferents" / name / pattern.format(camera="overhead"),
                                    cell.capture("overhead").rgb))
        cell.move_tool(wrist_photo_pose(cell, cfg))
        for name, show in objects:
            info[name] = {**show(), "light": light}
            for cam in BACKGROUND_CAMERAS[1:]:
                written.append(save_png(out_dir / "interferents" / name / pattern.format(camera=cam),
                                        cell.capture(cam).rgb))
        cell.home()
    return written, info


def clutter_objects(cell: SimCell, cfg: PhotoSessionConfig) -> list[tuple[str, Callable[[], dict]]]:
    """(name, show) per clutter object: ``show()`` parks every foreign geom and stain of the
    contaminated cell out of view but one, resized (8–28 mm, large enough to cut out) and laid at
    the bin centre, and returns its description."""
    import mujoco

    m = cell.model
    names = [m.geom(i).name for i in range(m.ngeom)]
    foreign = [i for i, n in enumerate(names) if n.startswith("foreign_")]
    hidden = foreign + [i for i, n in enumerate(names) if n.startswith("stain_")]
    m.geom_sameframe[hidden] = 0  # else MuJoCo ignores geom_pos of a geom compiled as "same frame as its body"
    rng = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), _CLUTTER_STREAM]))
    b = cell.config.bin
    kinds = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
             int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule"}
    objects = []
    for k, gid in enumerate(foreign[: cfg.clutter]):
        size = rng.uniform(0.004, 0.014, 3)
        kind = kinds.get(int(m.geom_type[gid]), "box")
        size[0] = max(size[0], 0.006) if kind != "box" else size[0]
        # a box rests on its face; a sphere, or a cylinder / capsule lying on its side, on its radius
        z = b.floor_thickness_m + (size[2] if kind == "box" else size[0])
        pos = np.array([b.center_xy_m[0], b.center_xy_m[1], z])
        rgba = m.geom_rgba[gid].copy()

        def show(gid=gid, size=size, pos=pos, kind=kind, rgba=rgba) -> dict:
            for g in hidden:
                m.geom_pos[g] = _FAR_M
            m.geom_size[gid] = size
            m.geom_pos[gid] = pos
            # A sleeping (static) body's geoms keep their last pose: recompute them once awake.
            flags = int(m.opt.enableflags)
            m.opt.enableflags = flags & ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
            try:
                mujoco.mj_forward(m, cell.data)
            finally:
                m.opt.enableflags = flags
            return {"kind": "clutter", "shape": kind, "size_m": [float(v) for v in size],
                    "rgba": [float(v) for v in rgba]}

        objects.append((f"clutter_{k + 1:02d}", show))
    return objects
