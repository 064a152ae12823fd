"""Pasting RGBA cut-outs onto a background, in occlusion order, with an instance map.

Pixels (OpenCV): ``(u, v) = (column, row)``, pixel centres at integers, y down.
Rotations are counter-clockwise as seen on screen (``cv2.getRotationMatrix2D``).
Cut-outs are carried premultiplied (RGB·α) so bilinear warping does not bleed
the colour of transparent pixels. A pixel belongs to a cut-out when its warped
α ≥ 128; a later (upper) cut-out takes the pixels it covers from the instance
map, so an occluded part loses exactly the covered pixels.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["paste_affine", "warp_cutout", "composite", "stain_patch", "MASK_ALPHA"]

MASK_ALPHA = 128  # warped alpha at or above this is "the object is here"


def paste_affine(
    src_size: tuple[int, int], center_dst: tuple[float, float], theta_rad: float,
    pre_scale: tuple[float, float], post_scale: tuple[float, float] = (1.0, 1.0),
) -> np.ndarray:
    """``(2, 3)`` affine from cut-out pixels to output pixels.

    ``A = diag(post_scale) · R(θ) · diag(pre_scale)`` and the cut-out's centre
    ``((w-1)/2, (h-1)/2)`` lands on ``center_dst``.

    Args:
        src_size: cut-out ``(width, height)``, pixels.
        center_dst: paste point ``(u, v)`` in output pixels.
        theta_rad: rotation, radians, counter-clockwise on screen.
        pre_scale: scale along the cut-out's own axes (the μ-free ratio of eq 1–2).
        post_scale: scale along the image axes (μ of eq 8–9 times background→output resize).
    """
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    R = np.array([[c, s], [-s, c]])
    A = np.diag(post_scale) @ R @ np.diag(pre_scale)
    src_c = np.array([(src_size[0] - 1) / 2.0, (src_size[1] - 1) / 2.0])
    t = np.asarray(center_dst, dtype=np.float64) - A @ src_c
    return np.column_stack([A, t])


def warp_cutout(premul: np.ndarray, M: np.ndarray, out_size: tuple[int, int]) -> tuple[tuple[int, int], np.ndarray] | None:
    """Warp a premultiplied ``(h, w, 4)`` cut-out by ``M`` into the part of the image it covers.

    Args:
        premul: ``(h, w, 4)`` uint8, RGB premultiplied by α.
        M: ``(2, 3)`` affine, cut-out pixels → output pixels.
        out_size: output ``(width, height)``.

    Returns:
        ``((x0, y0), patch)`` with ``patch`` ``(rows, cols, 4)`` uint8 placed at column
        ``x0``, row ``y0``; None when the cut-out falls outside the image.
    """
    h, w = premul.shape[:2]
    corners = np.array([[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [-0.5, h - 0.5, 1], [w - 0.5, h - 0.5, 1]])
    pts = corners @ M.T
    x0 = max(0, int(math.floor(pts[:, 0].min())))
    y0 = max(0, int(math.floor(pts[:, 1].min())))
    x1 = min(out_size[0], int(math.ceil(pts[:, 0].max())) + 1)
    y1 = min(out_size[1], int(math.ceil(pts[:, 1].max())) + 1)
    if x1 <= x0 or y1 <= y0:
        return None
    Ms = M.copy()
    Ms[0, 2] -= x0
    Ms[1, 2] -= y0
    patch = cv2.warpAffine(premul, Ms, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
    return (x0, y0), patch


def composite(canvas: np.ndarray, instances: np.ndarray | None, origin: tuple[int, int],
              patch: np.ndarray, instance_id: int) -> None:
    """Alpha-composite ``patch`` over ``canvas`` in place ("over", premultiplied).

    Args:
        canvas: ``(H, W, 3)`` uint8 RGB, modified in place.
        instances: ``(H, W)`` uint16 instance ids, modified in place (pixels with
            α ≥ 128 become ``instance_id``; 0 for unlabelled interferents); None skips it.
        origin: ``(x0, y0)`` of the patch in the canvas.
        patch: ``(rows, cols, 4)`` uint8 premultiplied RGBA.
        instance_id: id written to ``instances``.
    """
    x0, y0 = origin
    rows, cols = patch.shape[:2]
    bg = canvas[y0:y0 + rows, x0:x0 + cols]
    a = patch[..., 3]
    inv = (255 - a).astype(np.uint16)[..., None]
    out = patch[..., :3].astype(np.uint16) + (bg.astype(np.uint16) * inv + 127) // 255
    np.minimum(out, 255, out=out)
    bg[...] = out
    if instances is not None:
        instances[y0:y0 + rows, x0:x0 + cols][a >= MASK_ALPHA] = instance_id


def stain_patch(rng: np.random.Generator, max_size_px: int) -> np.ndarray:
    """A procedural stain (oil/dirt blot): soft-edged random ellipses, premultiplied RGBA.

    Args:
        rng: random generator (consumed).
        max_size_px: upper bound on the stain's extent in output pixels.

    Returns:
        ``(s, s, 4)`` uint8 premultiplied patch, opacity ≤ 0.7.
    """
    s = max(8, int(rng.integers(max(8, max_size_px // 4), max(9, max_size_px) + 1)))
    alpha = np.zeros((s, s), np.uint8)
    for _ in range(int(rng.integers(1, 4))):
        c = (int(rng.integers(s // 4, 3 * s // 4 + 1)), int(rng.integers(s // 4, 3 * s // 4 + 1)))
        ax = (max(1, int(rng.integers(s // 8, s // 3 + 1))), max(1, int(rng.integers(s // 8, s // 3 + 1))))
        cv2.ellipse(alpha, c, ax, float(rng.uniform(0, 180)), 0, 360, 255, -1)
    alpha = cv2.GaussianBlur(alpha, (0, 0), max(1.0, s / 16))
    opacity = float(rng.uniform(0.25, 0.7))
    a = np.round(alpha.astype(np.float32) * opacity).astype(np.uint16)
    colour = rng.integers(10, 120, size=3).astype(np.uint16)  # dark oil, rust, dust
    rgb = ((a[..., None] * colour + 127) // 255).astype(np.uint8)
    return np.ascontiguousarray(np.dstack([rgb, a.astype(np.uint8)]))
