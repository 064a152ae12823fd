"""Per-sample photometric and geometric augmentation, with the label transforms.

Photometric steps (image only): brightness, contrast, gamma (one 256-entry
LUT), colour-channel shuffle, Gaussian blur, Gaussian noise. Geometric steps:
horizontal / vertical flips, applied identically to the image, the class mask,
the instance map and the labels (:func:`flip_point`, :func:`flip_theta_deg`).
Every draw comes from the sample's generator, in a fixed order, so the same
seed gives the same bytes.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from binpick.synth.config import AugmentConfig

__all__ = ["sample_augment", "tone_lut", "flip_image", "flip_point", "flip_theta_deg", "apply_photometric"]


def sample_augment(rng: np.random.Generator, cfg: AugmentConfig) -> dict[str, Any]:
    """Draw the augmentation of one sample.

    Always consumes the same number of coin flips (8), then one value per
    applied step, so a step's parameters do not shift the others' streams.

    Returns:
        Only the applied steps, e.g. ``{"hflip": True, "gamma": 1.1, "noise_sigma": 3.2,
        "noise_seed": 123}``; JSON-ready, recorded in the sample's label.
    """
    coins = rng.random(8)
    out: dict[str, Any] = {}
    if coins[0] < cfg.p_hflip:
        out["hflip"] = True
    if coins[1] < cfg.p_vflip:
        out["vflip"] = True
    if coins[2] < cfg.p_brightness:
        out["brightness"] = round(float(rng.uniform(*cfg.brightness)), 6)
    if coins[3] < cfg.p_contrast:
        out["contrast"] = round(float(rng.uniform(*cfg.contrast)), 6)
    if coins[4] < cfg.p_gamma:
        out["gamma"] = round(float(np.exp(rng.uniform(np.log(cfg.gamma[0]), np.log(cfg.gamma[1])))), 6)
    if coins[5] < cfg.p_channel_shuffle:
        out["channel_order"] = [int(c) for c in rng.permutation(3)]
    if coins[6] < cfg.p_blur:
        out["blur_sigma"] = round(float(rng.uniform(*cfg.blur_sigma)), 6)
    if coins[7] < cfg.p_noise:
        out["noise_sigma"] = round(float(rng.uniform(*cfg.noise_sigma)), 6)
        out["noise_seed"] = int(rng.integers(0, 2**31 - 1))
    return out


def tone_lut(brightness: float = 0.0, contrast: float = 1.0, gamma: float = 1.0) -> np.ndarray:
    """``(256,)`` uint8 LUT: ``((x + b - 0.5)·c + 0.5)^γ`` on ``x ∈ [0, 1]``, clipped."""
    x = np.arange(256, dtype=np.float64) / 255.0
    x = np.clip((x + brightness - 0.5) * contrast + 0.5, 0.0, 1.0) ** gamma
    return np.round(x * 255.0).astype(np.uint8)


def flip_image(img: np.ndarray, hflip: bool, vflip: bool) -> np.ndarray:
    """Flip an ``(H, W[, C])`` array left-right and/or up-down (contiguous copy when flipped)."""
    if hflip:
        img = img[:, ::-1]
    if vflip:
        img = img[::-1]
    return np.ascontiguousarray(img) if (hflip or vflip) else img


def flip_point(u: float, v: float, width: int, height: int, hflip: bool, vflip: bool) -> tuple[float, float]:
    """Pixel ``(u, v)`` (centres at integers) after the flips: ``u → W - 1 - u``, ``v → H - 1 - v``."""
    return (width - 1 - u if hflip else u), (height - 1 - v if vflip else v)


def flip_theta_deg(theta_deg: float, hflip: bool, vflip: bool) -> float:
    """Direction (degrees, CCW on screen) of the cut-out's +x axis after the flips.

    A horizontal flip maps θ to 180° − θ, a vertical flip to −θ, both to θ + 180°
    (a flipped cut-out is also mirrored: the label records the flips). Result in [0, 360).
    """
    t = theta_deg
    if hflip:
        t = 180.0 - t
    if vflip:
        t = -t
    return float(t % 360.0)


def apply_photometric(img: np.ndarray, params: dict[str, Any]) -> np.ndarray:
    """Apply the photometric steps of ``params`` (from :func:`sample_augment`) to ``(H, W, 3)`` uint8."""
    b, c, g = params.get("brightness", 0.0), params.get("contrast", 1.0), params.get("gamma", 1.0)
    if (b, c, g) != (0.0, 1.0, 1.0):
        img = cv2.LUT(img, tone_lut(b, c, g))
    if "channel_order" in params:
        img = np.ascontiguousarray(img[..., params["channel_order"]])
    if "blur_sigma" in params:
        img = cv2.GaussianBlur(img, (0, 0), params["blur_sigma"])
    if "noise_sigma" in params:
        rng = np.random.default_rng(params["noise_seed"])
        noise = rng.standard_normal(img.shape, dtype=np.float32) * np.float32(params["noise_sigma"])
        img = np.clip(img.astype(np.float32) + noise, 0, 255).round().astype(np.uint8)
    return img
