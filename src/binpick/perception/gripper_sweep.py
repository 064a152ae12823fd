"""The gripper swept along a path, against the scene's depth: does any part of the tool hit what the camera saw?

The tool is a few capsules in the tool frame (TCP at the cup's lip or between the finger tips, +z along
the approach, into the part): the cup, the rod up to the flange, the wrist cameras' bar. At poses along
the approach and the retreat, a scene point inside a capsule (less a tolerance for the sensor's noise) is
a collision; the points in front of the lip (the surface the cup lands on) never are.

Frames and units: base frame, tool frame (``T_base_tool``), metres.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from binpick.geometry.transforms import invert_T, transform_points

__all__ = ["Capsule", "suction_tool_capsules", "sweep_poses", "swept_hits"]


@dataclass(frozen=True)
class Capsule:
    """A segment ``a_m`` → ``b_m`` (tool frame) swollen by ``radius_m``; ``name`` says which part it is."""

    name: str
    a_m: tuple[float, float, float]
    b_m: tuple[float, float, float]
    radius_m: float


def suction_tool_capsules(params: Mapping[str, float], housing_radius_m: float = 0.02) -> tuple[Capsule, ...]:
    """The suction tool from its description's ``params`` (``cup_radius_m``, ``cup_height_m``, ``rod_radius_m``,
    ``lip_offset_m``, ``camera_offset_m``, ``stereo_baseline_m``; absent ones are left out): the cup from
    the lip back, the rod to the flange, and the camera bar (across tool x, ``housing_radius_m`` thick)."""
    r_cup = float(params.get("cup_radius_m", 0.015))
    h_cup = float(params.get("cup_height_m", 0.012))
    out = [Capsule("cup", (0.0, 0.0, -h_cup / 2), (0.0, 0.0, -h_cup / 2), r_cup)]  # the bellows, about its middle
    lip = params.get("lip_offset_m")
    if lip is not None:
        out.append(Capsule("rod", (0.0, 0.0, -h_cup), (0.0, 0.0, -float(lip)), float(params.get("rod_radius_m", 0.008))))
        base = params.get("stereo_baseline_m")
        cam = params.get("camera_offset_m")
        if base is not None and cam is not None:
            z = -(float(lip) - float(cam))
            out.append(Capsule("camera bar", (-float(base) / 2, 0.0, z), (float(base) / 2, 0.0, z), housing_radius_m))
    return tuple(out)


def sweep_poses(waypoints: Sequence[np.ndarray], step_m: float = 0.01) -> list[np.ndarray]:
    """``(4, 4)`` tool poses at most ``step_m`` apart along the straight moves between ``waypoints`` (each
    move keeps its start's orientation; the last pose is the last waypoint)."""
    out: list[np.ndarray] = []
    for T0, T1 in zip(waypoints[:-1], waypoints[1:]):
        d = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        n = max(1, int(np.ceil(d / step_m)))
        for f in np.arange(n) / n:
            T = np.array(T0, float)
            T[:3, 3] = T0[:3, 3] + f * (T1[:3, 3] - T0[:3, 3])
            out.append(T)
    out.append(np.array(waypoints[-1], float))
    return out


def _inside(points_tool: np.ndarray, c: Capsule, tolerance_m: float) -> np.ndarray:
    a, b = np.asarray(c.a_m, float), np.asarray(c.b_m, float)
    ab = b - a
    t = np.clip(((points_tool - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    d = np.linalg.norm(points_tool - (a + t[:, None] * ab), axis=1)
    return d < c.radius_m - tolerance_m


def swept_hits(scene_base_m: np.ndarray, poses: Sequence[np.ndarray], capsules: Sequence[Capsule],
               tolerance_m: float = 0.002, lip_clearance_m: float = 0.008) -> dict[str, int]:
    """Per capsule, the scene points it runs into at any of ``poses`` (``T_base_tool``); an empty dict is a
    clear path. Points less than ``lip_clearance_m`` behind the lip plane are never counted: the landing
    surface, the part held under the cup, and what the seal's own clearance test already judged (8 mm).

    Args:
        scene_base_m: ``(N, 3)`` what the camera saw, base frame (NaN rows are ignored).
        poses: the tool poses along the path.
        capsules: the tool.
        tolerance_m: a point must lie this far inside a capsule (the depth's noise).
    """
    pts = np.asarray(scene_base_m, float)
    pts = pts[np.isfinite(pts).all(axis=1)]
    hits: dict[str, set[int]] = {}
    if not len(pts):
        return {}
    reach = max(np.linalg.norm(np.r_[c.a_m]) + c.radius_m for c in capsules) + \
        max(np.linalg.norm(np.r_[c.b_m]) + c.radius_m for c in capsules)
    for T in poses:
        near = np.flatnonzero(np.linalg.norm(pts - T[:3, 3], axis=1) < reach)
        if not len(near):
            continue
        local = transform_points(invert_T(T), pts[near])
        behind = local[:, 2] < -lip_clearance_m
        for c in capsules:
            inside = behind & _inside(local, c, tolerance_m)
            if inside.any():
                hits.setdefault(c.name, set()).update(near[inside].tolist())
    return {k: len(v) for k, v in hits.items()}
