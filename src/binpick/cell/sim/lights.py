"""Light presets of the cell (seed 000 §4.1): strong, weak and mixed light.

The model has a key light and two fills; a preset sets their colour,
intensity and direction in the compiled model, so changing light needs no
recompilation. ``mixed`` draws direction, colour and intensity per episode.
"""

from __future__ import annotations

import mujoco
import numpy as np

from binpick.cell.sim.config import LIGHT_PRESETS
from binpick.errors import UnknownNameError

SCENE_LIGHTS = ("key", "fill_a", "fill_b")


def apply_light_preset(model: mujoco.MjModel, preset: str, rng: np.random.Generator) -> dict:
    """Set the scene lights for ``preset``; returns what was set (recorded per episode)."""
    if preset not in LIGHT_PRESETS:
        raise UnknownNameError("light preset", preset, LIGHT_PRESETS)
    ids = [model.light(n).id for n in SCENE_LIGHTS]
    if preset == "strong":
        diffuse = [(0.85, 0.85, 0.85), (0.3, 0.3, 0.3), (0.3, 0.3, 0.3)]
        dirs = [(0, 0, -1), (-0.5, -0.4, -1), (0.4, 0.5, -1)]
        ambient = 0.15
    elif preset == "weak":
        diffuse = [(0.16, 0.16, 0.15), (0.05, 0.05, 0.05), (0.05, 0.05, 0.05)]
        dirs = [(0, 0, -1), (-0.5, -0.4, -1), (0.4, 0.5, -1)]
        ambient = 0.03
    else:  # mixed: random direction, colour and intensity per light
        diffuse, dirs = [], []
        for _ in ids:
            intensity = rng.uniform(0.1, 0.9)
            tint = rng.uniform(0.75, 1.0, 3)
            diffuse.append(tuple(intensity * tint / tint.max()))
            tilt, az = rng.uniform(0, 0.8), rng.uniform(0, 2 * np.pi)
            dirs.append((np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)))
        ambient = float(rng.uniform(0.02, 0.2))
    for i, d, v in zip(ids, diffuse, dirs, strict=True):
        model.light_diffuse[i] = d
        vec = np.asarray(v, float)
        model.light_dir[i] = vec / np.linalg.norm(vec)
    model.vis.headlight.ambient[:] = ambient
    return {
        "preset": preset,
        "ambient": float(ambient),
        "diffuse": [list(map(float, d)) for d in diffuse],
        "dir": [list(map(float, model.light_dir[i])) for i in ids],
    }


def set_ring_light(model: mujoco.MjModel, on: bool, intensity: float = 0.6) -> None:
    """Switch the wrist-centre camera's ring light (seed 001's LEDs)."""
    lid = model.light("ring_light").id
    model.light_diffuse[lid] = (intensity, intensity, intensity) if on else (0.0, 0.0, 0.0)
