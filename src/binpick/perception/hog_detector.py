"""Seed 001's part detector (§2.1, §4.1): HOG features, a linear SVM, a sliding window (training:
:mod:`binpick.perception.hog_training`).

HOG (Dalal & Triggs) is computed here in numpy because OpenCV 5 moved
``cv2.HOGDescriptor`` (and ``cv2.ml``) to opencv_contrib's xobjdetect. It is
OpenCV's algorithm with its defaults (``derivAperture=1``, ``winSigma`` =
block side / 4, L2-Hys with threshold 0.2, no gamma correction, unsigned
gradients): centred ``[-1, 0, 1]`` derivatives with reflect-101 borders, each
pixel's magnitude split between its two nearest of ``nbins`` orientation bins
over [0°, 180°) (bin centres at ``(b + 0.5) · 180° / nbins``), then between the
cells of its block bilinearly (tent weights around the cell centres), weighted
by a Gaussian centred on the block (``exp(-((i - B/2)² + (j - B/2)²) / 2σ²)``,
pixel indices i, j in the block); block histograms normalised as OpenCV does
(``v / (‖v‖ + 0.1·len)``, clipped at 0.2, ``/ (‖v‖ + 1e-3)``). Gradients are
taken on the whole image, so a window's descriptor is the same whether it is
cut out first or scored in place (as in OpenCV). Colour images are converted
to grey first (OpenCV instead takes the channel with the largest gradient).

Descriptor layout (differs from OpenCV's column-major order): blocks row by
row (top to bottom, left to right), within a block cells row by row, then bins.

Images are ``(H, W)`` or ``(H, W, 3)`` RGB uint8. Boxes are ``(x, y, w, h)``
float pixels in ``cv2.Rect`` meaning (:mod:`binpick.perception.pose_labels`):
the window's top-left pixel and its size in the input image's pixels; their
IoU, NMS and scoring are :mod:`binpick.perception.boxes`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from binpick.atomic_io import write_json_atomic
from binpick.errors import ConfigError, DatasetError, ImageError
from binpick.json_artefact import read_json_artefact
from binpick.perception.boxes import Detections, non_max_suppression

__all__ = [
    "HogConfig", "HogDetector", "hog_descriptor", "pyramid_levels", "window_grid", "window_descriptor",
    "window_scores", "detect", "save_detector", "load_detector",
]

FORMAT = "binpick-hog-detector/1"


@dataclass(frozen=True)
class HogConfig:
    """HOG geometry (thesis §4.1: 64×64 window, 16×16 blocks, 8×8 cells), search and training settings.

    Attributes:
        win_size_px, block_size_px, block_stride_px, cell_size_px, nbins: square HOG geometry, pixels.
        win_stride_px: window step, a multiple of the block stride.
        pyramid_scale: ratio (> 1) between successive searched window sizes.
        min_window_px, max_window_px: searched window sizes in input pixels (None: up to the image).
        score_threshold: SVM score (``w·x + b``) a detection needs.
        nms_iou: a detection overlapping a better one by more than this IoU is dropped.
        svm_c: weight of the (class-balanced) squared hinge loss against ``½‖w‖²``.
        hard_negative_rounds: retrainings on the windows of the negative images that score above
            ``hard_negative_score`` (0 = none).
        random_negatives_per_image: windows drawn at random from each negative image first.
        max_hard_negatives_per_round: the highest-scoring ones are kept.
        flip_positives: add left-right mirrored positives.
        rotate_positives: add the positives turned by 90°, 180° and 270° (and their mirrors with
            ``flip_positives``): the eye-in-hand camera sees the part at any roll.
        scene_negative_iou: hard negatives are also mined from the scene images given to
            :func:`binpick.perception.hog_training.train_detector`: windows whose IoU with every
            part's box there is below this
            (windows on clutter, between parts, or on a part's edge; the part-free images alone
            teach nothing about those).
        seed: seed of the random negative windows.
    """

    win_size_px: int = 64
    block_size_px: int = 16
    block_stride_px: int = 8
    cell_size_px: int = 8
    nbins: int = 9
    win_stride_px: int = 8
    pyramid_scale: float = 1.2
    min_window_px: float = 64.0
    max_window_px: float | None = None
    score_threshold: float = 0.0
    nms_iou: float = 0.3
    svm_c: float = 0.01
    hard_negative_rounds: int = 3
    hard_negative_score: float = -1.0
    random_negatives_per_image: int = 20
    max_hard_negatives_per_round: int = 3000
    flip_positives: bool = True
    rotate_positives: bool = True
    scene_negative_iou: float = 0.3
    seed: int = 0

    def __post_init__(self) -> None:
        ints = ("win_size_px", "block_size_px", "block_stride_px", "cell_size_px", "nbins", "win_stride_px")
        for name in ints + ("random_negatives_per_image", "max_hard_negatives_per_round"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name in ints else 0):
                raise ConfigError(f"HogConfig.{name} must be a {'positive' if name in ints else 'non-negative'} "
                                  f"integer, got {v!r}")
        w, b, s, c = self.win_size_px, self.block_size_px, self.block_stride_px, self.cell_size_px
        if b % c or b > w or (w - b) % s or self.win_stride_px % s:
            raise ConfigError(f"HOG geometry window {w}, block {b}, block stride {s}, cell {c}, window stride "
                              f"{self.win_stride_px} is inconsistent: the block must be whole cells, fit the "
                              "window in whole block strides, and the window stride be a multiple of the block "
                              "stride (e.g. 64, 16, 8, 8, 8)")
        checks = [
            (self.pyramid_scale > 1.0, "pyramid_scale must be > 1 (e.g. 1.2)"),
            (self.min_window_px >= 1, "min_window_px must be >= 1 pixel"),
            (self.max_window_px is None or self.max_window_px >= self.min_window_px,
             "max_window_px must be None or >= min_window_px"),
            (0.0 < self.nms_iou <= 1.0, "nms_iou must be in (0, 1]"),
            (0.0 < self.scene_negative_iou <= 1.0, "scene_negative_iou must be in (0, 1] (e.g. 0.3)"),
            (self.svm_c > 0, "svm_c must be positive (e.g. 0.01)"),
            (isinstance(self.hard_negative_rounds, int) and self.hard_negative_rounds >= 0,
             "hard_negative_rounds must be a non-negative integer"),
            (all(math.isfinite(v) for v in (self.score_threshold, self.hard_negative_score)),
             "score_threshold and hard_negative_score must be finite"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ConfigError(f"HogConfig: {msg}")

    @property
    def blocks_per_window(self) -> int:
        """Blocks along one side of the window (7 for the thesis's geometry)."""
        return (self.win_size_px - self.block_size_px) // self.block_stride_px + 1

    @property
    def block_length(self) -> int:
        """Values per block: cells per block × nbins (36)."""
        return (self.block_size_px // self.cell_size_px) ** 2 * self.nbins

    @property
    def descriptor_size(self) -> int:
        """Length of one window's descriptor (1764)."""
        return self.blocks_per_window ** 2 * self.block_length


@dataclass(frozen=True, eq=False)
class HogDetector:
    """A trained detector: window score ``weights · descriptor + bias``; ``weights`` ``(descriptor_size,)``."""

    config: HogConfig
    weights: np.ndarray
    bias: float


# --- HOG -------------------------------------------------------------------------------------------

def _gray(image: np.ndarray) -> np.ndarray:
    if image.dtype != np.uint8 or not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise ImageError(f"HOG needs an (H, W) or (H, W, 3) RGB uint8 image, got {image.dtype} {image.shape}")
    g = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    return g.astype(np.float32)


def _cell_weights(cfg: HogConfig) -> np.ndarray:
    """``(cells per block, B)``: Gaussian block window × tent weight of pixel i in cell t (one axis)."""
    b, c = cfg.block_size_px, cfg.cell_size_px
    i = np.arange(b, dtype=np.float64)
    gauss = np.exp(-((i - b / 2.0) ** 2) / (2.0 * (b / 4.0) ** 2))
    tent = np.maximum(0.0, 1.0 - np.abs((i + 0.5) / c - 0.5 - np.arange(b // c)[:, None]))
    return (tent * gauss).astype(np.float32)


def _strided_sums(x: np.ndarray, w: np.ndarray, stride: int) -> np.ndarray:
    """Weighted sums of ``x`` over windows along its first axis.

    Args:
        x: ``(N, ...)``.
        w: ``(T, B)`` weights of the B samples of a window, for each of T outputs.
        stride: step between window starts.

    Returns:
        ``(n, T, ...)`` with ``n = (N - B) // stride + 1``: ``out[k, t] = Σ_i w[t, i] · x[k·stride + i]``.
        Where ``B`` is a multiple of the stride the windows are summed from ``B / stride`` shifted chunk
        products (matrix products, no window copies), else from a sliding-window view.
    """
    t, b = w.shape
    n = (x.shape[0] - b) // stride + 1
    rest = x.shape[1:]
    flat = x.reshape(x.shape[0], -1)
    if b % stride:
        out = np.einsum("nrb,tb->ntr", sliding_window_view(flat, b, axis=0)[::stride], w)
    else:
        m = b // stride
        chunks = flat[:(n + m - 1) * stride].reshape(n + m - 1, stride, -1)
        out = np.matmul(w[:, :stride], chunks[:n])
        for j in range(1, m):
            out += np.matmul(w[:, j * stride:(j + 1) * stride], chunks[j:j + n])
    return out.reshape((n, t) + rest)


def _blocks(gray: np.ndarray, cfg: HogConfig) -> np.ndarray:
    """``(nby, nbx, block_length)`` normalised block histograms of a float32 grey image (blocks at
    multiples of the block stride); ``ImageError`` when the image is smaller than the window."""
    if min(gray.shape) < cfg.win_size_px:
        raise ImageError(f"image {gray.shape} is smaller than the {cfg.win_size_px}-px HOG window")
    p = np.pad(gray, 1, mode="reflect")  # numpy's "reflect" is OpenCV's BORDER_REFLECT_101
    dx, dy = p[1:-1, 2:] - p[1:-1, :-2], p[2:, 1:-1] - p[:-2, 1:-1]
    mag = np.sqrt(dx * dx + dy * dy)
    # a pixel of orientation θ ∈ (-π, π] votes for bins ⌊θ·nbins/π - ½⌋ and the next (mod nbins, unsigned
    # gradients); shifted by nbins + 1 the value is positive, so truncation floors it
    a = np.arctan2(dy, dx) * np.float32(cfg.nbins / np.pi) + np.float32(cfg.nbins + 0.5)
    cell = a.astype(np.intp)  # ⌊θ·nbins/π - ½⌋ + nbins + 1, in 0 .. 2·nbins
    upper = mag * (a - cell)
    wrap = np.arange(-cfg.nbins - 1, cfg.nbins + 1) % cfg.nbins
    h0 = wrap[cell.ravel()]
    h1 = wrap[cell.ravel() + 1]
    votes = np.zeros(gray.size * cfg.nbins, np.float32)
    base = np.arange(0, gray.size * cfg.nbins, cfg.nbins, dtype=np.intp)
    votes[base + h0] = (mag - upper).ravel()
    votes[base + h1] = upper.ravel()
    votes = votes.reshape(gray.shape + (cfg.nbins,))
    w, s = _cell_weights(cfg), cfg.block_stride_px
    by_rows = _strided_sums(votes, w, s)  # (nby, cells, W, nbins)
    by_cols = _strided_sums(np.moveaxis(by_rows, 2, 0), w, s)  # (nbx, cells, nby, cells, nbins)
    hist = by_cols.transpose(2, 0, 3, 1, 4)  # (nby, nbx, row cell, column cell, nbins)
    hist = hist.reshape(hist.shape[0], hist.shape[1], -1)
    hist = np.minimum(hist / (np.linalg.norm(hist, axis=2, keepdims=True) + 0.1 * hist.shape[2]), 0.2)
    return (hist / (np.linalg.norm(hist, axis=2, keepdims=True) + 1e-3)).astype(np.float32)


def _window(blocks: np.ndarray, wy: int, wx: int, cfg: HogConfig) -> np.ndarray:
    """Descriptor ``(descriptor_size,)`` of the window whose top-left block is ``(wy, wx)``."""
    n = cfg.blocks_per_window
    return blocks[wy:wy + n, wx:wx + n].reshape(-1)


def hog_descriptor(patch: np.ndarray, config: HogConfig = HogConfig()) -> np.ndarray:
    """``(descriptor_size,)`` float32 HOG of a patch, area-resized to the window size first if needed."""
    g = _gray(patch)
    win = config.win_size_px
    if g.shape != (win, win):
        g = cv2.resize(g, (win, win), interpolation=cv2.INTER_AREA)
    return _window(_blocks(g, config), 0, 0, config)


def pyramid_levels(image: np.ndarray, cfg: HogConfig) -> Iterator[tuple[float, float, np.ndarray]]:
    """Pyramid levels ``(sx, sy, blocks)``: input pixels per level pixel along x and y, block grid."""
    gray = _gray(image)
    h, w = gray.shape
    largest = min(h, w) if cfg.max_window_px is None else min(h, w, cfg.max_window_px)
    window = float(cfg.min_window_px)
    while window <= largest + 1e-9:
        f = cfg.win_size_px / window
        size = (max(int(round(w * f)), 1), max(int(round(h * f)), 1))
        if min(size) < cfg.win_size_px:
            break
        level = cv2.resize(gray, size, interpolation=cv2.INTER_AREA if f < 1 else cv2.INTER_LINEAR)
        yield w / size[0], h / size[1], _blocks(level, cfg)
        window *= cfg.pyramid_scale


def window_grid(blocks: np.ndarray, cfg: HogConfig) -> tuple[int, int]:
    """``(nwy, nwx)`` windows of a level; window (i, j) starts at block ``(i, j) · win_stride / block_stride``."""
    n, step = cfg.blocks_per_window, cfg.win_stride_px // cfg.block_stride_px
    return (blocks.shape[0] - n) // step + 1, (blocks.shape[1] - n) // step + 1


def window_descriptor(blocks: np.ndarray, wy: int, wx: int, cfg: HogConfig) -> np.ndarray:
    """Descriptor of window ``(wy, wx)`` of :func:`_grid`."""
    step = cfg.win_stride_px // cfg.block_stride_px
    return _window(blocks, wy * step, wx * step, cfg)


def window_scores(blocks: np.ndarray, weights: np.ndarray, bias: float, cfg: HogConfig) -> np.ndarray:
    """``(nwy, nwx)`` window scores ``weights · descriptor + bias`` of one level (see :func:`_grid`)."""
    n, step = cfg.blocks_per_window, cfg.win_stride_px // cfg.block_stride_px
    nwy, nwx = window_grid(blocks, cfg)
    # every block's dot product with each of the n² block weights at once, then summed at their offsets
    per_block = blocks.astype(np.float64) @ weights.reshape(n * n, -1).T  # (nby, nbx, n²)
    out = np.full((nwy, nwx), bias, np.float64)
    for i in range(n):
        for j in range(n):
            out += per_block[i:i + (nwy - 1) * step + 1:step, j:j + (nwx - 1) * step + 1:step, i * n + j]
    return out


# --- detection, storage --------------------------------------------------------------------------

def detect(detector: HogDetector, image: np.ndarray) -> Detections:
    """Sliding-window detection over the image pyramid, then NMS.

    Window sizes ``min_window_px · pyramid_scale^k`` (input pixels) up to
    ``max_window_px`` or the image; each level is the image resized so that
    the window is ``win_size_px``, searched at ``win_stride_px`` steps.

    Args:
        detector: trained detector.
        image: ``(H, W)`` or ``(H, W, 3)`` RGB uint8.

    Returns:
        Detections scoring above ``score_threshold`` that survive NMS at ``nms_iou``.
    """
    cfg = detector.config
    boxes, scores = [], []
    for sx, sy, blocks in pyramid_levels(image, cfg):
        s = window_scores(blocks, detector.weights, detector.bias, cfg)
        wy, wx = np.nonzero(s > cfg.score_threshold)
        step = cfg.win_stride_px
        boxes.append(np.column_stack([wx * step * sx, wy * step * sy, np.full(len(wx), cfg.win_size_px * sx),
                                      np.full(len(wx), cfg.win_size_px * sy)]))
        scores.append(s[wy, wx])
    all_boxes = np.vstack(boxes) if boxes else np.zeros((0, 4))
    all_scores = np.concatenate(scores) if scores else np.zeros(0)
    keep = non_max_suppression(all_boxes, all_scores, cfg.nms_iou)
    return Detections(all_boxes[keep].reshape(-1, 4), all_scores[keep])


def save_detector(detector: HogDetector, path: Path) -> Path:
    """Write the detector as JSON (format, config, bias, weights; floats round-trip exactly); returns ``path``."""
    write_json_atomic(Path(path), {"format": FORMAT, "config": dataclasses.asdict(detector.config),
                                   "bias": float(detector.bias), "weights": detector.weights.tolist()})
    return Path(path)


def load_detector(path: Path) -> HogDetector:
    """Read a detector written by :func:`save_detector`.

    Raises:
        DatasetError: missing, unreadable or not a binpick HOG detector, or weights of the wrong length.
        ConfigError: the stored config is invalid.
    """
    path = Path(path)
    info = read_json_artefact(path, FORMAT, "binpick HOG detector", "train and save a detector first",
                              "save the detector again")
    fields = {f.name for f in dataclasses.fields(HogConfig)}
    unknown = set(info.get("config", {})) - fields
    if unknown:
        raise ConfigError(f"{path}: unknown HogConfig fields {sorted(unknown)}; valid: {sorted(fields)}")
    config = HogConfig(**info.get("config", {}))
    weights = np.asarray(info.get("weights", []), dtype=np.float64)
    if weights.shape != (config.descriptor_size,) or not isinstance(info.get("bias"), (int, float)):
        raise DatasetError(f"{path} has {weights.size} weights and bias {info.get('bias')!r}; its config needs "
                           f"{config.descriptor_size} and a number: save the detector again")
    return HogDetector(config, weights, float(info["bias"]))
