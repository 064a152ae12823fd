"""The first level's fine step: the wrist network on the overhead image, then the part nearest the CFN.

Beyond seed 000. The CFN regresses one point from a 4 × 4 grid of pooled features
of a 256 × 256 image of the whole scene (about 2.5 mm per input pixel here); its
answers scatter by centimetres, its one output may fall between parts, and an
interferent can pull it away. The segmenter was trained on the wrist views, where
a part appears at a known metric scale: windows of the overhead image cut to the
footprint the wrist camera sees at the standard height show the parts at that
scale. Tiled over the bin, they give every silhouette; those of the part's size,
colour and shape (measured on the part photos) are candidates, and the one nearest
the CFN's answer is the fix: its centroid ray meets the working plane at the
refined point. Nothing is trained for this step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.cell.interface import Frame
from binpick.geometry.camera import pixel_to_plane, project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.perception.blobs import find_blobs
from binpick.perception.networks import Segment
from binpick.perception.part_look import LookConfig, PartLook, area_bounds_m2, part_silhouette

__all__ = ["RefineConfig", "Candidate", "crop_window", "tile_centres", "part_candidates", "refine_on_overhead"]


@dataclass(frozen=True)
class RefineConfig:
    """Settings of the overhead fine step (lengths in metres).

    Attributes:
        enabled: off: the first level is the CFN alone (the paper's).
        footprint_m: ``(width, height)`` of the scene one window covers on the working plane: the wrist
            camera's view at the standard height, so the part appears at the segmenter's training scale.
        overlap_m: windows overlap by at least this, so every part lies whole inside one of them.
        margin_m: the windows cover the region grown by this (a part along a wall lies whole in one too).
        max_shift_m: candidates further than this from the CFN's answer are not taken (None: any).
        threshold: foreground probability cut.
    """

    enabled: bool = True
    footprint_m: tuple[float, float] = (0.30, 0.225)
    overlap_m: float = 0.10
    margin_m: float = 0.05
    max_shift_m: float | None = None
    threshold: float = 0.5


@dataclass(frozen=True)
class Candidate:
    """One part-like silhouette on the overhead image."""

    point_base_m: np.ndarray  # (3,) centroid ray on the working plane
    area_m2: float
    pixel: np.ndarray  # (2,) centroid in the overhead image


def crop_window(frame: Frame, point_base_m: np.ndarray, footprint_m: tuple[float, float]) -> tuple[int, int, int, int]:
    """``(u0, v0, width, height)`` pixels of the overhead image covering ``footprint_m`` around a plane point.

    The scale is the camera's focal length over the point's depth; the window may reach past the image
    (the crop pads it).
    """
    P_cam = transform_points(invert_T(frame.T_base_camera), np.asarray(point_base_m, float)[None])
    z = max(float(P_cam[0, 2]), 1e-6)
    u, v = project_points(P_cam, frame.intrinsics)[0]  # the window's centre in the (distorted) image
    w = int(round(footprint_m[0] * frame.intrinsics.fx / z))
    h = int(round(footprint_m[1] * frame.intrinsics.fy / z))
    return int(round(u - w / 2)), int(round(v - h / 2)), w, h


def tile_centres(lo_xy_m: np.ndarray, hi_xy_m: np.ndarray, footprint_m: tuple[float, float],
                 overlap_m: float) -> list[np.ndarray]:
    """Centres ``(2,)`` of windows of ``footprint_m`` that cover the rectangle ``lo..hi`` (metres) and
    overlap their neighbours by at least ``overlap_m``."""
    axes = []
    for k in range(2):
        lo, hi, f = float(lo_xy_m[k]), float(hi_xy_m[k]), footprint_m[k]
        if hi - lo <= f:
            axes.append([(lo + hi) / 2])
            continue
        n = int(np.ceil((hi - lo - overlap_m) / max(f - overlap_m, 1e-6)))
        axes.append(list(np.linspace(lo + f / 2, hi - f / 2, max(n, 2))))
    return [np.array([x, y]) for y in axes[1] for x in axes[0]]


def _crop(rgb: np.ndarray, window: tuple[int, int, int, int]) -> np.ndarray:
    """The window of ``rgb``, zero-padded where it leaves the image."""
    u0, v0, w, h = window
    H, W = rgb.shape[:2]
    out = np.zeros((h, w, 3), np.uint8)
    su0, sv0, su1, sv1 = max(u0, 0), max(v0, 0), min(u0 + w, W), min(v0 + h, H)
    if su1 > su0 and sv1 > sv0:
        out[sv0 - v0:sv1 - v0, su0 - u0:su1 - u0] = rgb[sv0:sv1, su0:su1]
    return out


def part_candidates(frame: Frame, segment: Segment, plane_z_m: float, lo_xy_m: np.ndarray, hi_xy_m: np.ndarray,
                    look: PartLook, cfg: RefineConfig = RefineConfig(),
                    look_cfg: LookConfig = LookConfig()) -> list[Candidate]:
    """Every silhouette of the part's size, colour and shape inside ``lo..hi`` grown by ``cfg.margin_m`` (base
    frame, metres): the blob, or the part within it (:func:`part_silhouette`).

    A silhouette touching its window's edge is cut; the overlapping window shows it whole. Silhouettes
    seen in two windows (closer than 2 cm on the plane) are kept once.
    """
    area_lo = area_bounds_m2(look, look_cfg)[0]
    lo_xy_m, hi_xy_m = np.asarray(lo_xy_m, float) - cfg.margin_m, np.asarray(hi_xy_m, float) + cfg.margin_m
    found: list[Candidate] = []
    for xy in tile_centres(lo_xy_m, hi_xy_m, cfg.footprint_m, cfg.overlap_m):
        window = crop_window(frame, np.r_[xy, plane_z_m], cfg.footprint_m)
        u0, v0, w, h = window
        if w < 16 or h < 16:
            continue
        crop = _crop(frame.rgb, window)
        px2_per_m2 = (w / cfg.footprint_m[0]) * (h / cfg.footprint_m[1])
        for b in find_blobs(segment(crop), cfg.threshold, max(int(area_lo * px2_per_m2), 8)):
            bu, bv, bw, bh = b.bbox_px
            if bu <= 0 or bv <= 0 or bu + bw >= w or bv + bh >= h:
                continue
            part = part_silhouette(crop, b.mask, 1.0 / px2_per_m2, look, look_cfg)
            if part is None:
                continue
            vs, us = np.nonzero(part)
            uv = np.array([us.mean() + u0, vs.mean() + v0])
            P = pixel_to_plane(uv, frame.intrinsics, frame.T_base_camera, np.array([0.0, 0.0, plane_z_m]),
                               np.array([0.0, 0.0, 1.0]))
            if P is None or not np.all((P[:2] >= lo_xy_m) & (P[:2] <= hi_xy_m)):
                continue
            if all(np.linalg.norm(P[:2] - c.point_base_m[:2]) > 0.02 for c in found):
                found.append(Candidate(P, float(part.sum()) / px2_per_m2, uv))
    return found


def refine_on_overhead(frame: Frame, point_base_m: np.ndarray, segment: Segment, plane_z_m: float,
                       lo_xy_m: np.ndarray, hi_xy_m: np.ndarray, look: PartLook,
                       cfg: RefineConfig = RefineConfig(), look_cfg: LookConfig = LookConfig()) -> Candidate | None:
    """The part candidate nearest the CFN's answer ``point_base_m`` (``(3,)``, base frame, metres).

    Args:
        frame: the overhead capture the CFN's answer came from.
        point_base_m: the CFN's answer on the working plane.
        segment: the wrist segmenter (RGB → part probability).
        plane_z_m: height of the working plane in the base frame.
        lo_xy_m, hi_xy_m: ``(2,)`` corners of the region parts lie in (the bin's interior).
        look: the part's areas and colour from its photos.
        cfg: window size, overlap and the largest shift.
        look_cfg: how close a silhouette's size and colour must come to the part's.

    Returns:
        The candidate, or None when none is found (within ``cfg.max_shift_m``).
    """
    cands = part_candidates(frame, segment, plane_z_m, np.asarray(lo_xy_m, float), np.asarray(hi_xy_m, float),
                            look, cfg, look_cfg)
    if not cands:
        return None
    best = min(cands, key=lambda c: float(np.linalg.norm(c.point_base_m[:2] - np.asarray(point_base_m)[:2])))
    if cfg.max_shift_m is not None and np.linalg.norm(best.point_base_m[:2] - point_base_m[:2]) > cfg.max_shift_m:
        return None
    return best
