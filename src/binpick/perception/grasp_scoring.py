"""Grasp choice of seed 003 §III-B at run time: sample patches, score 18 attitudes each, take the best.

``choose_grasp`` composes :func:`~binpick.perception.grasp_patches.sample_grasp_points`
(inside the image, the detection box or the instance mask, §IV-B),
:func:`~binpick.perception.grasp_patches.crop_patches`, :func:`score_patches`
(the trained ``grasp`` network through :class:`binpick.models.predictor.Predictor`,
onnxruntime) and :func:`~binpick.perception.grasp_angles.best_grasp` (the
patch and attitude with the highest success probability).

The network's 18 outputs are independent binary classifiers, so the scores are
``sigmoid(logit)`` per output (not a softmax over angles): each is the predicted
probability that a grasp at that 10° attitude at the patch centre succeeds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from binpick.errors import ConfigError, ImageError
from binpick.perception.grasp_angles import (
    N_ANGLE_BINS,
    GraspChoice,
    ranked_grasps,
)
from binpick.perception.grasp_patches import (
    SamplingMethod,
    crop_patches,
    sample_grasp_points,
)

if TYPE_CHECKING:
    from binpick.models.predictor import Predictor

__all__ = ["GRASP_OUTPUT", "choose_grasp", "infer_sampling_method", "rank_grasps", "score_patches", "sigmoid"]

GRASP_OUTPUT = "binary_logits"  # GraspAngleNet.OUTPUT: the predictor hands the logits back as they are


def sigmoid(x: np.ndarray) -> np.ndarray:
    """``1 / (1 + e^{−x})`` without overflow warnings (float64)."""
    x = np.asarray(x, np.float64)
    return np.exp(-np.logaddexp(0.0, -x))


def score_patches(predictor: Predictor, patches: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Per-attitude success probabilities of grasp patches.

    Args:
        predictor: a loaded ``grasp`` model (``Predictor.load(model_dir)``; its output must be
            ``"binary_logits"``).
        patches: ``(N, S, S, 3)`` uint8 RGB patches centred on the grasp positions (``N`` may be 0);
            resized to the model's input size when ``S`` differs (as at training).
        batch_size: patches per network call (bounds the memory; the result does not depend on it).

    Returns:
        ``(N, 18)`` float64 in ``[0, 1]``: column ``k`` the probability that a grasp at ``k · 10°`` succeeds.
    """
    info_out = predictor.info.get("output")
    if info_out != GRASP_OUTPUT:
        raise ConfigError(f"the predictor's model {predictor.name!r} gives {info_out!r} outputs, not the grasp "
                          f"network's per-angle logits: load a model trained as the grasp kind", step="train",
                          inputs={"kind": "grasp"})
    p = np.asarray(patches)
    if p.ndim != 4 or p.shape[3] != 3 or p.shape[1] != p.shape[2] or p.dtype != np.uint8:
        raise ImageError(f"patches must be (N, S, S, 3) uint8 RGB, got {p.shape} {p.dtype}")
    if isinstance(batch_size, bool) or int(batch_size) != batch_size or batch_size < 1:
        raise ConfigError(f"batch_size must be a positive integer, got {batch_size!r}")
    if len(p) == 0:
        return np.zeros((0, N_ANGLE_BINS), np.float64)
    out = []
    for a in range(0, len(p), int(batch_size)):
        logits = predictor(predictor.prepare(list(p[a:a + int(batch_size)])))
        if logits.ndim != 2 or logits.shape[1] != N_ANGLE_BINS:
            raise ConfigError(f"the grasp model gives {logits.shape[1:]} outputs per patch, not {N_ANGLE_BINS}")
        out.append(sigmoid(logits))
    return np.concatenate(out)


def infer_sampling_method(region: ArrayLike | None) -> SamplingMethod:
    """``"image"`` for None, ``"box"`` for 4 numbers ``(x, y, w, h)``, ``"contour"`` for a 2-D mask."""
    if region is None:
        return "image"
    r = np.asarray(region)
    if r.shape == (4,):
        return "box"
    if r.ndim == 2:
        return "contour"
    raise ConfigError(f"region must be None, a box (x, y, w, h) or an (H, W) mask, got shape {r.shape}")


def choose_grasp(image: np.ndarray, region: ArrayLike | None, method: SamplingMethod | None, n_patches: int,
                 rng: np.random.Generator, predictor: Predictor, patch_px: int | None = None,
                 margin_px: int = 0, batch_size: int = 256) -> GraspChoice:
    """The grasp (position, attitude) with the highest predicted success over ``n_patches`` sampled patches.

    Args:
        image: ``(H, W, 3)`` uint8 RGB image.
        region: the detection's instance mask ``(H, W)`` (non-zero = object), its box ``(x, y, w, h)``
            pixels, or None (the whole image).
        method: ``"contour"`` (inside the mask; the paper's choice), ``"box"`` or ``"image"``
            (:func:`~binpick.perception.grasp_patches.sample_grasp_points`); None: from ``region``'s kind
            (:func:`infer_sampling_method`).
        n_patches: grasp positions to sample (the paper: 200).
        rng: the generator the positions are drawn from.
        predictor: the loaded ``grasp`` model.
        patch_px: side of the patch cut from ``image`` around each position, pixels (larger than the
            fingertips' footprint, §III-B); resized to the network input. None: the network's input size.
        margin_px: for ``"contour"``, keep positions this far inside the mask.
        batch_size: patches per network call.

    Returns:
        The :class:`~binpick.perception.grasp_angles.GraspChoice` (``uv_px``, ``theta_rad``, ``angle_bin``,
        ``score`` = the success probability, ``index`` = the patch's sample number).
    """
    return rank_grasps(image, region, method, n_patches, rng, predictor, 1, patch_px, margin_px, batch_size)[0]


def rank_grasps(image: np.ndarray, region: ArrayLike | None, method: SamplingMethod | None, n_patches: int,
                rng: np.random.Generator, predictor: Predictor, k: int, patch_px: int | None = None,
                margin_px: int = 0, batch_size: int = 256) -> list[GraspChoice]:
    """The ``k`` best (position, attitude) pairs over ``n_patches`` sampled patches, best first (arguments
    as :func:`choose_grasp`'s, whose choice is the first); a planner walks down the list when the best is
    out of reach."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ImageError(f"image must be (H, W, 3) uint8 RGB, got {img.shape} {img.dtype}")
    if method is None:
        method = infer_sampling_method(region)
    if patch_px is None:
        if predictor.input_shape is None:
            raise ConfigError("the model folder does not say its input size: pass patch_px")
        patch_px = int(predictor.input_shape[1])
    points = sample_grasp_points(method, n_patches, rng, img.shape, box=region if method == "box" else None,
                                 mask=region if method == "contour" else None, margin_px=margin_px)
    scores = score_patches(predictor, crop_patches(img, points, int(patch_px)), batch_size)
    return ranked_grasps(scores, points, k)
