"""Seed 000's two-level control (§3, §4.3): its settings and pure steps.

One cycle of the recipe (:mod:`binpick.recipes.two_level`, stages
:mod:`binpick.stages.overhead_fix` and :mod:`binpick.stages.stereo_servo`):
locate a part on the overhead image (the CFN, then the part-like silhouette
nearest its answer that the wrist segmenter finds on windows tiled over the
bin: :mod:`binpick.perception.overhead_refine`), wait until that fix is
motionless (< 12 mm over 1 s) → move the tool to the standard height above it →
servo on the wrist-pair estimate until the part's centre is under the middle of
the two lenses (or the iteration limit) → descend along the estimated surface
normal with the vacuum on → verify, lift, place, return. If the wrist pair sees
no part, retract and restart the first level with that spot masked out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from binpick.cell.workspace import Box
from binpick.control.suction_pick import SuctionPickConfig
from binpick.perception.overhead_refine import RefineConfig
from binpick.perception.part_look import LookConfig
from binpick.perception.stereo_part import StereoConfig, StereoEstimate

__all__ = ["TwoLevelConfig", "scan_points", "tilt_deg", "pickable", "trusted"]


@dataclass(frozen=True)
class TwoLevelConfig:
    """Settings of the two-level controller (lengths in metres, times in seconds)."""

    # The first level's working plane: the top of a part lying flat (the bin floor plus the part's height, from
    # the photo session: the silhouettes seen from above are mostly that face). None: from the photos.
    plane_z_m: float | None = None
    # A stereo estimate lower than this is a stain or a flat interferent on the floor, not the part (which
    # stands at least half its flat height above it). None: from the photos, like ``plane_z_m``.
    min_part_z_m: float | None = None
    standard_height_m: float = 0.30  # tool above the part for the wrist view (seed 000 §4.3.1)
    still_window_s: float = 1.0  # §3: motionless = moved < still_tol_m over still_window_s
    still_tol_m: float = 0.012
    still_period_s: float = 0.25
    still_timeout_s: float = 5.0
    servo_tol_m: float = 0.003  # lateral error under which the part counts as centred
    max_iterations: int = 8  # servo iterations per attempt (seed 000: mean 3.5, max 8)
    # A part whose stereo normal is steeper than this is left for a later cycle (its spot masked like a failed
    # one): the suction lip seals only within about 6° of the face, and in the cell tilted approaches along the
    # estimated normal sealed 0 of 7 times (every pick at an estimated tilt under 5° sealed but 6 of 94).
    max_tilt_deg: float = 6.0
    # An estimate whose fitted plane lies further than this from the two centroids' own depth (eq 24) is
    # looked at again: one of the two is wrong. In the cell, right estimates stayed within 7 mm; 13-19 mm came
    # with flat parts put 35 mm high, and with parts tilted 20-43° seen as flat from a second view (which did
    # not seal); 28 mm and more with a wrong pairing of centroids under a right plane. Where no other view
    # agrees, the first estimate stands.
    max_plane_offset_m: float = 0.010
    # An estimate that is not trusted (too steep, too low, or its two depths apart) is looked at again from views
    # shifted this far along and across the stereo baseline; the first trusted one of the same part is taken
    # (0: no second looks). In weak light the view from straight above put some flat parts 35 mm too high and
    # 11-21° tilted, view after view (14 of 144 parts stayed in the bins); a view 4 cm along the baseline saw
    # them right.
    second_look_m: float = 0.04
    repeat_radius_m: float = 0.03  # a fix this close to one already tried counts as the same spot
    move_speed_m_s: float = 0.6
    settle_s: float = 0.15  # wait after each servo move before the next capture
    refine: RefineConfig = field(default_factory=RefineConfig)
    look: LookConfig = field(default_factory=LookConfig)  # how closely a silhouette must match the part photos
    stereo: StereoConfig = field(default_factory=StereoConfig)
    pick: SuctionPickConfig = field(default_factory=lambda: SuctionPickConfig(overtravel_m=0.03))


def scan_points(bin_box: Box | None) -> list[np.ndarray]:
    """``(2,)`` centres of a 2 × 2 grid over the bin's interior: where the wrist pair looks when the CFN
    cannot help (none without a bin)."""
    if bin_box is None:
        return []
    lo, hi = np.asarray(bin_box.lo[:2]), np.asarray(bin_box.hi[:2])
    return [lo + (hi - lo) * np.array(f) for f in ((0.25, 0.25), (0.75, 0.25), (0.75, 0.75), (0.25, 0.75))]


def tilt_deg(est: StereoEstimate) -> float:
    """The estimated surface normal's angle from vertical, degrees."""
    return float(np.degrees(np.arccos(np.clip(est.normal_base[2], -1.0, 1.0))))


def pickable(est: StereoEstimate, cfg: TwoLevelConfig) -> bool:
    """Flat enough for the cup, and standing above the floor as a part does (not a stain)."""
    low = cfg.min_part_z_m is not None and est.point_base_m[2] < cfg.min_part_z_m
    return not low and tilt_deg(est) <= cfg.max_tilt_deg


def trusted(est: StereoEstimate, cfg: TwoLevelConfig) -> bool:
    """Pickable, and its fitted plane where its centroids meet (the pair's two depths agree)."""
    return pickable(est, cfg) and abs(est.plane_offset_m) <= cfg.max_plane_offset_m
