"""Staging seed 001's placements: the part resting (flat or inclined) in the bin, neighbours around it.

A placement is drawn from ``(seed, placement index)`` alone: the part's
inclination, yaw and position, how many neighbours lie flat around it (one of
them propping its raised side, sometimes), and the light. Parts are put
exactly where drawn (:meth:`~binpick.collect.stager.Stager.place_part`: no
physics acts until the next motion), so an inclined part stays inclined, as if
propped by something under it.

Frames and units: base frame, metres, radians; part frame: the part's mesh frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.description import BinRegion
from binpick.collect.pose_config import PoseCaptureConfig
from binpick.collect.stager import Stager
from binpick.geometry.transforms import make_T, rotation_about_axis, transform_points

__all__ = ["POSE_STREAM", "Placement", "PoseScene", "grasp_point_part", "resting_pose", "stage_neighbours",
           "stage_placement"]

POSE_STREAM = 0x706F7365  # "pose": the random stream of the pose dataset
_Z = np.array([0.0, 0.0, 1.0])


def grasp_point_part(vertices: np.ndarray) -> np.ndarray:
    """``(3,)`` centre of the part's top face in the part frame: ``(0, 0, max z)`` of its mesh (metres)."""
    return np.array([0.0, 0.0, float(np.asarray(vertices)[:, 2].max())])


def resting_pose(vertices: np.ndarray, R: np.ndarray, xy_m: tuple[float, float] | np.ndarray,
                 floor_z_m: float) -> np.ndarray:
    """``(4, 4)`` part pose with rotation ``R``, centre over ``xy_m``, its lowest vertex on the floor."""
    lowest = float((np.asarray(vertices) @ np.asarray(R).T)[:, 2].min())
    return make_T(R, np.array([xy_m[0], xy_m[1], floor_z_m - lowest]))


@dataclass(frozen=True, eq=False)
class PoseScene:
    """The parts of the pose captures' scene.

    Attributes:
        target: the id of the part the samples are of.
        neighbours: the ids of the other parts (all of the target's kind), laid around it or removed.
        vertices: ``(N, 3)`` the part's mesh vertices, part frame, metres (every part: the same kind).
        bin: the bin they lie in.
    """

    target: int
    neighbours: tuple[int, ...]
    vertices: np.ndarray
    bin: BinRegion


@dataclass(frozen=True, eq=False)
class Placement:
    """One staged placement: its index, the target's ``(4, 4)`` ``T_base_part``, its inclination (degrees)
    and the light preset."""

    index: int
    T_base_part: np.ndarray
    incline_deg: float
    light: str


def stage_placement(stager: Stager, scene: PoseScene, cfg: PoseCaptureConfig, p: int) -> Placement:
    """Put the target at placement ``p``'s drawn pose, its neighbours around it, and set the light (a
    function of ``(cfg.seed, p)`` only)."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, POSE_STREAM, p]))
    b = scene.bin
    flat = rng.random() < cfg.flat_fraction
    incline = 0.0 if flat else float(rng.uniform(0.0, np.radians(cfg.max_incline_deg)))
    a = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(a), np.sin(a), 0.0])
    yaw = rng.uniform(-np.pi, np.pi)
    R = rotation_about_axis(axis, incline) @ rotation_about_axis(_Z, yaw)
    xy = np.asarray(b.center_xy_m) + rng.uniform(-1, 1, 2) * np.asarray(cfg.placement_half_range_m)
    T = resting_pose(scene.vertices, R, xy, b.floor_z_m)
    stager.place_part(scene.target, T)
    stage_neighbours(stager, scene, cfg, rng, T, prop=not flat and rng.random() < cfg.prop_share)
    light = cfg.lights[p % len(cfg.lights)]
    stager.set_light(light, [cfg.seed, POSE_STREAM, p, 1])
    return Placement(p, T, float(np.degrees(incline)), light)


def stage_neighbours(stager: Stager, scene: PoseScene, cfg: PoseCaptureConfig, rng: np.random.Generator,
                     T_part: np.ndarray, prop: bool) -> None:
    """Lay a drawn number of the neighbours flat around the target (each clear of the others' footprints
    and of the target's, inside the bin), the first under the target's raised side when ``prop``; remove
    the rest."""
    ids = scene.neighbours
    n = int(rng.integers(cfg.neighbours[0], cfg.neighbours[1] + 1)) if ids else 0
    b, verts = scene.bin, scene.vertices
    radius = float(np.linalg.norm(verts[:, :2], axis=1).max())
    half = np.asarray(b.inner_size_m) / 2.0 - radius
    target = transform_points(T_part, verts)
    taken = [T_part[:2, 3]]
    placed = 0
    for k in range(n):
        for _ in range(30):
            if prop and k == 0:  # under the raised side: opposite to where the top face leans
                lean = T_part[:2, 2]
                d = -lean / np.linalg.norm(lean) if np.linalg.norm(lean) > 1e-6 else np.array([1.0, 0.0])
                xy = T_part[:2, 3] + d * rng.uniform(1.2, 2.0) * radius
            else:
                a = rng.uniform(0, 2 * np.pi)
                xy = T_part[:2, 3] + rng.uniform(2.05, 3.0) * radius * np.array([np.cos(a), np.sin(a)])
            R = rotation_about_axis(_Z, rng.uniform(-np.pi, np.pi))
            T = resting_pose(verts, R, xy, b.floor_z_m)
            clear = all(np.linalg.norm(xy - q) >= 2.05 * radius for q in taken[1:]) and \
                np.all(np.abs(xy - np.asarray(b.center_xy_m)) <= half) and _below(target, T, verts, radius)
            if clear:
                stager.place_part(ids[placed], T)
                taken.append(xy)
                placed += 1
                break
    for pid in ids[placed:]:
        stager.remove_part(pid)


def _below(target_vertices: np.ndarray, T_other: np.ndarray, vertices: np.ndarray, radius: float) -> bool:
    """Whether the part at ``T_other`` (flat) stays under the target's mesh: every target vertex over its
    footprint (within ``radius`` in xy) is above its top (a coarse no-intersection test, metres)."""
    top = float(transform_points(T_other, vertices)[:, 2].max())
    over = np.linalg.norm(target_vertices[:, :2] - T_other[:2, 3], axis=1) < radius
    return bool(np.all(target_vertices[over, 2] > top + 0.001))
