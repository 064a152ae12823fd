"""Parts no recipe was tuned on: STL meshes with random shape parameters, written by the comparison bench.

Three shape families, drawn in turn: a puck over a random convex polygon, a frustum (a revolved
trapezoid) and a block with two chamfered edges of random size. Every size is drawn, never one of the
built-in parts'; each mesh is convex and watertight, 30–85 mm across (metres inside, STL in metres), and
its flat faces are drawn large enough for the cell's 15 mm suction cup (a bench of parts no cup can seal
on would measure the part, not the recipe).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from binpick.atomic_io import write_bytes_atomic
from binpick.cell.sim.parts.primitives import convex_hull, revolve
from binpick.cell.sim.parts.suction_sites import find_suction_sites
from binpick.errors import ConfigError

__all__ = ["MESH_KINDS", "random_mesh_parts", "random_part_points"]

MESH_KINDS = ("polygon_puck", "frustum", "chamfered_block")
SITE_CUP_RADIUS_M = 0.018  # every part has a flat face that takes the cell's 15 mm cup with 3 mm to spare
MAX_DRAWS = 100


def _polygon_puck(rng: np.random.Generator) -> np.ndarray:
    n = int(rng.integers(5, 10))
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    radius_m = rng.uniform(0.022, 0.036) * rng.uniform(0.8, 1.0, n)
    height_m = rng.uniform(0.015, 0.035)
    xy = np.column_stack([radius_m * np.cos(angles), radius_m * np.sin(angles)])
    return np.vstack([np.column_stack([xy, np.zeros(n)]), np.column_stack([xy, np.full(n, height_m)])])


def _frustum(rng: np.random.Generator) -> np.ndarray:
    r1 = rng.uniform(0.021, 0.030)  # the small cap still takes a 15 mm cup with room to spare
    r0 = r1 * rng.uniform(1.1, 1.4)
    h = rng.uniform(0.015, 0.035)
    vertices, _ = revolve(np.array([[0.0, 0.0], [r0, 0.0], [r1, h], [0.0, h]]), 32)
    return vertices


def _chamfered_block(rng: np.random.Generator) -> np.ndarray:
    sx, sy, sz = rng.uniform(0.040, 0.070), rng.uniform(0.030, 0.050), rng.uniform(0.015, 0.035)
    c1, c2 = rng.uniform(0.003, 0.4 * sz, 2)
    hx, hy = sx / 2, sy / 2
    pts = [[x, y, 0.0] for x in (-hx, hx) for y in (-hy, hy)]
    pts += [[-hx, -hy, sz], [-hx, hy, sz]]  # the left top edge sharp
    pts += [[hx - c1, -hy, sz], [hx - c1, hy, sz], [hx, -hy, sz - c1], [hx, hy, sz - c1]]  # right top chamfered
    pts = [[x, y, z] for x, y, z in pts if not (y > 0 and z == 0.0 and x > 0)]
    pts += [[hx, hy - c2, 0.0], [hx - c2, hy, 0.0]]  # one vertical edge chamfered at the base
    return np.array(pts, float)


_FAMILIES = {"polygon_puck": _polygon_puck, "frustum": _frustum, "chamfered_block": _chamfered_block}


def random_part_points(kind: str, rng: np.random.Generator) -> np.ndarray:
    """``(N, 3)`` points (metres) whose convex hull is one random part of family ``kind``."""
    return _FAMILIES[kind](rng)


def random_mesh_parts(folder: Path, count: int, seed: int) -> tuple[Path, ...]:
    """``count`` STL files in ``folder`` (``random_<k>_<family>.stl``), families in turn, shapes drawn from
    ``seed``: the same seed writes the same files. Existing files of the same name are rewritten."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for k in range(count):
        kind = MESH_KINDS[k % len(MESH_KINDS)]
        vertices, faces = _pickable_hull(kind, rng)
        mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=True)
        path = folder / f"random_{k}_{kind}.stl"
        write_bytes_atomic(path, mesh.export(file_type="stl"))
        out.append(path)
    return tuple(out)


def _pickable_hull(kind: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random part of family ``kind`` with a flat face the cup fits on: drawn again while none fits (a
    polygon of clustered corners can be too narrow for the cup)."""
    for _ in range(MAX_DRAWS):
        vertices, faces = convex_hull(random_part_points(kind, rng))
        if len(find_suction_sites(vertices, faces, SITE_CUP_RADIUS_M)[0]):
            return vertices, faces
    raise ConfigError(f"random mesh parts: no {kind} with a face for a {SITE_CUP_RADIUS_M * 1000:.0f} mm cup in "
                      f"{MAX_DRAWS} draws")
