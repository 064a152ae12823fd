"""One synthetic sample: layout (eq 1–12 plus extras) → composite → augment → labels.

Geometry choice for resized outputs (series 1, 256×256): paste points and η are
computed in the *original* background pixel geometry (``m_back × n_back``, where
the calibration applies), then the whole affine is scaled by
``(W_out / m_back, H_out / n_back)`` and the cut-out is warped once, directly at
the output size, onto the background resized once (``INTER_AREA``) to the output
size. This equals pasting at full size and resizing the composite, up to
interpolation, at a fraction of the cost.

The paste point of a cut-out is where its image centre lands. Several target
parts per image: the grid part (the *primary*, instance 1) carries the series-1
label ``(m, n)`` even when other objects overlap it; the others (instances 2…)
get uniform random positions and angles; interferents are drawn in the same
z-order but never labelled; stains lie on the background under everything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from binpick.geometry.camera import CameraIntrinsics
from binpick.synth.augment import apply_photometric, flip_image, flip_point, flip_theta_deg, sample_augment
from binpick.synth.compose import composite, paste_affine, stain_patch, warp_cutout
from binpick.synth.config import SynthConfig
from binpick.synth.grid import (grid_points_m, metres_to_pixels, pixels_to_mn, rotations_deg,
                                unravel_candidate)
from binpick.synth.inputs import Background, CutOut
from binpick.synth.resize import base_ratio, normalized_coords, radial_mu

__all__ = ["Job", "RenderedSample", "render_sample", "sample_rng"]

_SAMPLE_STREAM = 0x73616D70  # "samp"


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of sample ``index``: a function of ``(seed, index)`` only, not of workers."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), _SAMPLE_STREAM, int(index)]))


@dataclass(frozen=True, eq=False)
class Job:
    """Everything a worker needs (picklable). ``bg_out[b]`` is background b at output size;
    ``intr[b]`` its calibration at its own size, or None for μ = 1."""

    config: SynthConfig
    view_m: tuple[float, float]
    backgrounds: tuple[Background, ...]
    bg_out: tuple[np.ndarray, ...]
    intr: tuple[CameraIntrinsics | None, ...]
    parts: tuple[CutOut, ...]
    interferents: tuple[CutOut, ...]
    candidates: np.ndarray
    shape: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class RenderedSample:
    """A rendered sample. ``base_key``/``dirty_rows``: the image equals background
    ``base_key = (b, hflip, vflip)`` outside the row spans (None after photometric changes)."""

    image: np.ndarray          # (H, W, 3) uint8 RGB
    instances: np.ndarray      # (H, W) uint16, 0 = background / interferent
    class_lut: np.ndarray      # (n_instances + 1,) uint8: instance id → class id
    label: dict[str, Any]
    base_key: tuple[int, bool, bool] | None
    dirty_rows: tuple[tuple[int, int], ...]

    @property
    def class_mask(self) -> np.ndarray:
        """``(H, W)`` uint8 class ids, 0 = background."""
        return self.class_lut[self.instances]


def _r(x: float) -> float:
    return round(float(x), 6)


def _place(job: Job, b: int, cut: CutOut, x_m: float, y_m: float, theta_deg: float) -> dict[str, Any]:
    """η, μ and the output-pixel affine of ``cut`` pasted at plane point ``(x_m, y_m)``."""
    cfg, (w_back, h_back) = job.config, job.view_m
    n_back, m_back = job.backgrounds[b].rgb.shape[:2]
    W, H = job.bg_out[b].shape[1], job.bg_out[b].shape[0]
    u_b, v_b = metres_to_pixels(x_m, y_m, w_back, h_back, m_back, n_back)
    intr = job.intr[b]
    if intr is None:
        mu = (1.0, 1.0)
    else:
        xy = normalized_coords(np.array([[u_b, v_b]]), intr)[0]
        mx, my = radial_mu(xy[0], xy[1], intr.dist[0], intr.dist[1])
        mu = (float(mx), float(my))
    base = base_ratio(cut.size_m[0], cut.size_m[1], w_back, h_back, cut.width, cut.height, m_back, n_back,
                      cfg.eta_x_form)
    u, v = metres_to_pixels(x_m, y_m, w_back, h_back, W, H)
    M = paste_affine((cut.width, cut.height), (u, v), math.radians(theta_deg), base,
                     (mu[0] * W / m_back, mu[1] * H / n_back))
    return {"M": M, "u": u, "v": v, "x_m": x_m, "y_m": y_m, "theta": theta_deg,
            "eta": (base[0] * mu[0], base[1] * mu[1]), "mu": mu, "uv_back": (u_b, v_b)}


def render_sample(job: Job, index: int) -> RenderedSample:
    """Render sample ``index`` (0-based position among the kept combinations)."""
    cfg = job.config
    rng = sample_rng(cfg.seed, index)
    b, p, k, j, i = unravel_candidate(int(job.candidates[index]), job.shape)
    w_back, h_back = job.view_m
    xs, ys = grid_points_m(cfg.n_x, cfg.n_y, w_back, h_back, cfg.grid)
    theta = float(rotations_deg(cfg.n_theta)[k])
    canvas = job.bg_out[b].copy()
    H, W = canvas.shape[:2]

    parts = [(p, _place(job, b, job.parts[p], float(xs[i]), float(ys[j]), theta))]
    for _ in range(int(rng.integers(cfg.extra_parts[0], cfg.extra_parts[1] + 1))):
        q = int(rng.integers(len(job.parts)))
        x, y, t = rng.uniform(0, w_back), rng.uniform(0, h_back), rng.uniform(0, 360)
        parts.append((q, _place(job, b, job.parts[q], float(x), float(y), float(t))))
    inter = []
    for _ in range(int(rng.integers(cfg.interferents[0], cfg.interferents[1] + 1))):
        q = int(rng.integers(len(job.interferents)))
        x, y, t = rng.uniform(0, w_back), rng.uniform(0, h_back), rng.uniform(0, 360)
        inter.append((q, _place(job, b, job.interferents[q], float(x), float(y), float(t))))

    # z-order, bottom to top: ("part", n) or ("interferent", n)
    others = [("part", n) for n in range(1, len(parts))] + [("interferent", n) for n in range(len(inter))]
    others = [others[o] for o in rng.permutation(len(others))] if others else []
    z = int(rng.integers(len(others) + 1)) if cfg.primary_z == "random" else len(others)
    order = others[:z] + [("part", 0)] + others[z:]

    rows: list[tuple[int, int]] = []  # row spans that differ from the background
    n_stains = int(rng.integers(cfg.stains[0], cfg.stains[1] + 1))
    for _ in range(n_stains):
        patch = stain_patch(rng, max(8, min(W, H) // 4))
        x0 = int(rng.integers(0, max(1, W - patch.shape[1] + 1)))
        y0 = int(rng.integers(0, max(1, H - patch.shape[0] + 1)))
        ph, pw = min(patch.shape[0], H - y0), min(patch.shape[1], W - x0)
        composite(canvas, None, (x0, y0), patch[:ph, :pw], 0)
        rows.append((y0, y0 + ph))

    instances = np.zeros((H, W), np.uint16)
    for kind, n in order:
        cut, pl = (job.parts[parts[n][0]], parts[n][1]) if kind == "part" else \
                  (job.interferents[inter[n][0]], inter[n][1])
        warped = warp_cutout(cut.premul, pl["M"], (W, H))
        if warped is not None:
            composite(canvas, instances, warped[0], warped[1], n + 1 if kind == "part" else 0)
            rows.append((warped[0][1], warped[0][1] + warped[1].shape[0]))

    aug = sample_augment(rng, cfg.augment)
    hf, vf = bool(aug.get("hflip")), bool(aug.get("vflip"))
    canvas = apply_photometric(flip_image(canvas, hf, vf), aug)
    instances = flip_image(instances, hf, vf)
    lut = np.zeros(len(parts) + 1, np.uint8)
    for n, (q, _) in enumerate(parts):
        lut[n + 1] = job.parts[q].class_id
    if vf:
        rows = [(H - y1, H - y0) for y0, y1 in rows]
    y_lo, y_hi = (min(r[0] for r in rows), max(r[1] for r in rows)) if rows else (0, 0)
    visible = np.bincount(instances[y_lo:y_hi].ravel(), minlength=len(parts) + 1)
    photometric = any(k not in ("hflip", "vflip") for k in aug)

    def record(cut: CutOut, pl: dict[str, Any]) -> dict[str, Any]:
        u, v = flip_point(pl["u"], pl["v"], W, H, hf, vf)
        x_m = w_back - pl["x_m"] if hf else pl["x_m"]
        y_m = h_back - pl["y_m"] if vf else pl["y_m"]
        m, nn = pixels_to_mn(u, v, W, H)
        return {"name": cut.name, "paste_px": [_r(u), _r(v)], "mn": [_r(m), _r(nn)],
                "paste_m": [_r(x_m), _r(y_m)], "paste_px_background": [_r(c) for c in pl["uv_back"]],
                "theta_deg": _r(flip_theta_deg(pl["theta"], hf, vf)),
                "eta": [_r(e) for e in pl["eta"]], "mu": [_r(e) for e in pl["mu"]]}

    part_labels = []
    for n, (q, pl) in enumerate(parts):
        rec = {"instance": n + 1, "class_id": job.parts[q].class_id, "primary": n == 0,
               **record(job.parts[q], pl), "visible_px": int(visible[n + 1]),
               "z": order.index(("part", n))}
        if n == 0:
            rec["grid_ijk"] = [i + 1, j + 1, k + 1]
        part_labels.append(rec)
    label = {
        "index": index, "background": job.backgrounds[b].name, "size": [W, H],
        "label_mn": part_labels[0]["mn"], "class_ids": [r["class_id"] for r in part_labels],
        "parts": part_labels,
        "interferents": [{**record(job.interferents[q], pl), "z": order.index(("interferent", n))}
                         for n, (q, pl) in enumerate(inter)],
        "stains": n_stains, "augment": aug,
    }
    return RenderedSample(canvas, instances, lut, label, None if photometric else (b, hf, vf), tuple(rows))


def resize_background(rgb: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """Background at output ``(width, height)`` (INTER_AREA when shrinking), or as is for None."""
    if size is None or (rgb.shape[1], rgb.shape[0]) == tuple(size):
        return rgb
    shrink = size[0] < rgb.shape[1] and size[1] < rgb.shape[0]
    return cv2.resize(rgb, tuple(size), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
