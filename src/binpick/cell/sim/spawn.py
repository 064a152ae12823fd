"""Filling the bin: random start poses in non-overlapping layers (the cell drops and settles them)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from binpick.cell.sim.config import BinConfig


def layered_drop_poses(
    radii_m: list[float], bin_cfg: BinConfig, rng: np.random.Generator
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Start poses (position (3,), quaternion wxyz (4,)) above the bin floor, one per part.

    Parts are laid on a jittered grid, layer over layer, with bounding spheres
    that touch neither each other nor the walls, so nothing starts
    interpenetrating; orientations are uniformly random. The order of
    ``radii_m`` is kept.
    """
    r_max = max(radii_m) if radii_m else 0.05
    layer_h = 2.0 * r_max + 0.004
    slots, jitter = _slots(r_max, bin_cfg)
    z0 = bin_cfg.floor_thickness_m + r_max + 0.01
    poses = []
    for i in range(len(radii_m)):
        layer, k = divmod(i, len(slots))
        x, y = slots[(k + layer) % len(slots)]
        jx, jy = rng.uniform(-1.0, 1.0, 2) * jitter
        pos = np.array([bin_cfg.center_xy_m[0] + x + jx, bin_cfg.center_xy_m[1] + y + jy, z0 + layer * layer_h])
        q = Rotation.random(random_state=rng).as_quat()  # x, y, z, w
        poses.append((pos, np.array([q[3], q[0], q[1], q[2]])))
    return poses


def slots_per_layer(r_max_m: float, bin_cfg: BinConfig) -> int:
    """How many parts of bounding radius r_max_m fit side by side in one drop layer."""
    return len(_slots(r_max_m, bin_cfg)[0])


def _slots(r_max: float, bin_cfg: BinConfig) -> tuple[list[tuple[float, float]], np.ndarray]:
    """Slot centres (bin frame) and the per-axis jitter that keeps spheres apart and off the walls."""
    spacing_min = 2.0 * r_max + 0.004
    axes, jitter = [], []
    for half_inner in (bin_cfg.inner_size_m[0] / 2, bin_cfg.inner_size_m[1] / 2):
        h = max(0.0, half_inner - r_max - 0.002)
        n = max(1, int(np.floor(2 * h / spacing_min)) + 1)
        if n == 1:
            axes.append(np.zeros(1))
            jitter.append(h)
        else:
            axes.append(np.linspace(-h, h, n))
            jitter.append(max(0.0, (2 * h / (n - 1) - spacing_min) / 2))
    return [(x, y) for x in axes[0] for y in axes[1]], np.asarray(jitter)
