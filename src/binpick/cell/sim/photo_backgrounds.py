"""A photo session's extra backgrounds: the empty bin under more lights, and the wrist pair over its corners.

Beyond the requested lights, each camera gets backgrounds under the other
presets and ``varied_NN`` lights (seeded draws of the random "mixed" light,
their own RNG stream) up to ``backgrounds`` per camera; the wrist pair also
looks from over the bin's corners and edges (walls, floor and arm in view),
where the servo starts when the first level is off, under every light.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import LIGHT_PRESETS, SimCellConfig
from binpick.cell.sim.photo_config import PhotoSessionConfig
from binpick.cell.sim.photo_shots import BACKGROUND_CAMERAS, save_png, wrist_photo_pose

__all__ = ["apply_background_light", "shoot_more_backgrounds", "wrist_offsets"]

_LIGHT_STREAM = 0x6C696768  # "ligh": the extra backgrounds' lights have their own RNG stream


def apply_background_light(cell: SimCell, name: str, index: int, seed: int) -> dict:
    """A preset by its name; ``varied_NN``: a seeded draw of the random (mixed) light."""
    from binpick.cell.sim.lights import apply_light_preset

    rng = np.random.default_rng(np.random.SeedSequence([int(seed), _LIGHT_STREAM, index]))
    return apply_light_preset(cell.model, name if name in LIGHT_PRESETS else "mixed", rng)


def shoot_more_backgrounds(out_dir: Path, cfg: PhotoSessionConfig, base: SimCellConfig,
                           names: tuple[str, ...]) -> tuple[list[str], dict]:
    """The empty bin under each light of ``names``: one cell, the light changed between shots (no rebuild)."""
    if not names:
        return [], {}
    cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light="strong", seed=cfg.seed,
                                       contamination=False))
    folder, written, lights = out_dir / "backgrounds", [], {}
    cell.home()
    for i, name in enumerate(names):
        lights[name] = apply_background_light(cell, name, i, cfg.seed)
        written.append(save_png(folder / "overhead" / f"{name}.png", cell.capture("overhead").rgb))
    cell.move_tool(wrist_photo_pose(cell, cfg))
    for i, name in enumerate(names):
        apply_background_light(cell, name, i, cfg.seed)
        for cam in BACKGROUND_CAMERAS[1:]:
            written.append(save_png(folder / cam / f"{name}.png", cell.capture(cam).rgb))
    # The wrist pair also looks from over the bin's corners (walls, floor and arm in view), where the
    # servo starts when the first level is off; each light is shot there too.
    all_names = (*cfg.lights, *names)
    for k, offset in enumerate(wrist_offsets(cell, cfg.wrist_positions), start=1):
        cell.move_tool(wrist_photo_pose(cell, cfg, offset))
        for i, name in enumerate(all_names):
            apply_background_light(cell, name, i - len(cfg.lights) if name in names else 0, cfg.seed)
            for cam in BACKGROUND_CAMERAS[1:]:
                written.append(save_png(folder / cam / f"{name}@pos{k}.png", cell.capture(cam).rgb))
    cell.home()
    return written, lights


def wrist_offsets(cell: SimCell, n: int) -> list[np.ndarray]:
    """Up to ``n - 1`` wrist photo offsets from the bin centre, over a 3 × 3 grid reaching 55 % of the
    way to the walls: corners first, then edge middles (the servo starts anywhere in the bin)."""
    half = np.asarray(cell.config.bin.inner_size_m) / 2 * 0.55
    grid = ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 0), (0, 1), (-1, 0), (0, -1))
    return [np.array(g, float) * half for g in grid][: max(n - 1, 0)]
