"""Where a parallel-jaw gripper closes on a depth segment, from the depth alone (no training).

A part seen from above is closed across its narrow side: the jaws straddle the segment along its minor
axis (and along its major one, where the stroke allows), opened to its width plus a margin each side,
the finger tips going down past its top. A grasp is kept when the jaws' stroke takes the width and the
depth shows room for both fingers all the way down: nothing of the scene within either finger's
footprint rises above the finger tips (a neighbour pressed against the part, a wall).

Frames and units: base frame (z up), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.errors import ConfigError

__all__ = ["JawSiteConfig", "JawSite", "jaw_sites"]


@dataclass(frozen=True)
class JawSiteConfig:
    """The tests of a jaw grasp (metres).

    Attributes:
        margin_m: each pad opens this far clear of the part's side, where the stroke allows ...
        min_margin_m: ... and at the least this far (a part that leaves less is too wide).
        depth_m: the finger tips go this far below the part's top (the grasp's own setting).
        floor_clearance_m: ... but stop this high above the floor.
        top_band_m: the part's top is its points within this of its highest.
        obstacle_m: a scene point this far above the finger tips, inside a finger's footprint, blocks it.
        max_blocking: this many blocking points are noise (flying pixels at the part's outline).
    """

    margin_m: float = 0.01
    min_margin_m: float = 0.003
    depth_m: float = 0.025
    floor_clearance_m: float = 0.002
    top_band_m: float = 0.01
    obstacle_m: float = 0.003
    max_blocking: int = 3

    def __post_init__(self) -> None:
        if not (0 <= self.min_margin_m <= self.margin_m and self.depth_m > 0 and self.top_band_m > 0 and self.obstacle_m >= 0
                and self.max_blocking >= 0 and self.floor_clearance_m >= 0):
            raise ConfigError(f"jaw sites: sizes must be positive (0 <= min_margin_m <= margin_m; obstacle_m, "
                              f"max_blocking >= 0); got {self}")


@dataclass(frozen=True)
class JawSite:
    """A grasp: ``point_base_m`` the top's centre (the surface point the grasp is planned from),
    ``closing_base`` the unit closing direction (horizontal), ``width_m`` the part across it,
    ``opening_m`` the jaws' opening, ``tip_z_m`` the finger tips' height."""

    point_base_m: np.ndarray
    closing_base: np.ndarray
    width_m: float
    opening_m: float
    tip_z_m: float


def jaw_sites(part_m: np.ndarray, scene_m: np.ndarray, floor_z_m: float, max_opening_m: float,
              finger_width_m: float, finger_thickness_m: float, cfg: JawSiteConfig = JawSiteConfig(),
              ) -> list[JawSite]:
    """The grasps of the part whose points are ``part_m``, narrowest opening first (at most two: across
    the minor axis, then the major).

    Args:
        part_m: ``(N, 3)`` the segment's points, base frame.
        scene_m: ``(M, 3)`` every point of the scene (the part's included), base frame.
        floor_z_m: the bin floor's height.
        max_opening_m: the jaws' stroke.
        finger_width_m, finger_thickness_m: a pad's size across and along the closing direction.
        cfg: the tests.
    """
    p = np.asarray(part_m, float)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 10:
        return []
    top_z = float(np.percentile(p[:, 2], 98))
    top = p[p[:, 2] > top_z - cfg.top_band_m]
    xy = p[:, :2]
    centre = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
    tip_z = max(top_z - cfg.depth_m, floor_z_m + cfg.floor_clearance_m)
    scene = np.asarray(scene_m, float)
    scene = scene[np.isfinite(scene).all(axis=1)]
    sites = []
    for axis in (vt[1], vt[0]):  # across the narrow side first
        along = (xy - centre) @ axis
        lo, hi = np.percentile(along, [1, 99])
        width = float(hi - lo)
        if width + 2 * cfg.min_margin_m > max_opening_m:
            continue
        opening = min(width + 2 * cfg.margin_m, max_opening_m)
        mid = centre + axis * (lo + hi) / 2
        across = np.array([-axis[1], axis[0]])
        if not all(_finger_free(scene, mid + side * axis * (opening / 2 + finger_thickness_m / 2), axis, across,
                                finger_thickness_m, finger_width_m, tip_z, cfg) for side in (1.0, -1.0)):
            continue
        point = np.r_[mid, float(top[:, 2].max())]
        sites.append(JawSite(point, np.r_[axis, 0.0], width, opening, tip_z))
    return sorted(sites, key=lambda s: s.opening_m)


def _finger_free(scene: np.ndarray, centre_xy: np.ndarray, axis: np.ndarray, across: np.ndarray,
                 thickness_m: float, width_m: float, tip_z_m: float, cfg: JawSiteConfig) -> bool:
    """Whether no more than ``cfg.max_blocking`` scene points inside a pad's footprint (``thickness_m``
    along ``axis``, ``width_m`` across it, centred on ``centre_xy``) rise above the finger tips."""
    d = scene[:, :2] - centre_xy
    inside = (np.abs(d @ axis) <= thickness_m / 2 + 0.002) & (np.abs(d @ across) <= width_m / 2 + 0.002)
    return int(np.count_nonzero(scene[inside, 2] > tip_z_m + cfg.obstacle_m)) <= cfg.max_blocking
