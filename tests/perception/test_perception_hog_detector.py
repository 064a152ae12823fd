"""Seed 001's HOG + linear SVM detector on synthetic scenes (bright rotated squares on texture)."""

import math

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, DatasetError, ImageError
from binpick.perception.boxes import box_iou, evaluate_detections
from binpick.perception.hog_detector import HogConfig, detect, hog_descriptor, load_detector, save_detector
from binpick.perception.hog_training import train_detector

BOX_PER_SIDE = 1.6  # a part of side a is framed by a box of side 1.6 a


def _background(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """Blurred noise plus a few dim line and blob distractors, float32 around 90."""
    img = cv2.GaussianBlur(rng.normal(0, 60, (h, w)).astype(np.float32), (0, 0), 2.0) + 90
    for _ in range(int(rng.integers(2, 5))):
        p, q = rng.integers(0, [w, h], 2), rng.integers(0, [w, h], 2)
        cv2.line(img, tuple(int(v) for v in p), tuple(int(v) for v in q), float(rng.uniform(120, 170)), 2)
    for _ in range(int(rng.integers(1, 3))):
        c = tuple(int(v) for v in rng.integers(0, [w, h], 2))
        cv2.circle(img, c, int(rng.integers(4, 12)), float(rng.uniform(130, 180)), -1)
    return img


def _draw_part(img: np.ndarray, rng: np.random.Generator, cu: float, cv_: float, side: float) -> None:
    pts = cv2.boxPoints(((cu, cv_), (side, side), float(rng.uniform(0, 90))))
    cv2.fillConvexPoly(img, np.round(pts * 16).astype(np.int32), float(rng.uniform(200, 240)), cv2.LINE_AA, 4)


def _finish(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)


def _positive(rng: np.random.Generator) -> np.ndarray:
    img = _background(rng, 64, 64)
    side = 64 / BOX_PER_SIDE * rng.uniform(0.92, 1.08)
    _draw_part(img, rng, 31.5 + rng.uniform(-2, 2), 31.5 + rng.uniform(-2, 2), side)
    return _finish(img, rng)


def _scene(rng: np.random.Generator, size: int = 200, parts: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A textured image with non-overlapping parts and their ``(N, 4)`` true boxes."""
    img, boxes = _background(rng, size, size), []
    while len(boxes) < parts:
        side = rng.uniform(26, 40)
        w = BOX_PER_SIDE * side
        c = rng.uniform(w / 2, size - w / 2, 2)
        box = np.array([c[0] + 0.5 - w / 2, c[1] + 0.5 - w / 2, w, w])
        if boxes and box_iou(box, np.array(boxes)).max() > 0:
            continue
        _draw_part(img, rng, c[0], c[1], side)
        boxes.append(box)
    return _finish(img, rng), np.array(boxes)


CONFIG = HogConfig(min_window_px=40, max_window_px=72, pyramid_scale=1.15, svm_c=0.01, hard_negative_rounds=2,
                   random_negatives_per_image=40, score_threshold=0.0, nms_iou=0.3, rotate_positives=False)


@pytest.fixture(scope="module")
def trained():
    rng = np.random.default_rng(1234)
    positives = [_positive(rng) for _ in range(120)]
    negatives = [_finish(_background(rng, 160, 160), rng) for _ in range(16)]
    return train_detector(positives, negatives, CONFIG)


def test_detects_held_out_parts(trained):
    assert trained.positives == 240 and trained.hard_negatives_per_round[0] > 0
    rng = np.random.default_rng(99)
    scenes = [_scene(rng) for _ in range(8)]
    preds = [detect(trained.detector, img) for img, _ in scenes]
    m = evaluate_detections(preds, [gt for _, gt in scenes], iou_threshold=0.5)
    assert m.true_positives + m.false_negatives == 24
    assert m.recall >= 0.8 and m.precision >= 0.8, m


def test_positive_variants_are_quarter_turns_and_mirrors():
    from binpick.perception.hog_training import _positive_variants

    p = np.arange(12, dtype=np.uint8).reshape(3, 4)
    out = _positive_variants([p], HogConfig())
    assert len(out) == 8 and all(o.flags["C_CONTIGUOUS"] for o in out)
    np.testing.assert_array_equal(out[1], np.rot90(p))
    np.testing.assert_array_equal(out[5], np.rot90(p)[:, ::-1])
    assert len(_positive_variants([p], HogConfig(rotate_positives=False, flip_positives=False))) == 1


def test_scene_hard_negatives_keep_away_from_every_part():
    from binpick.perception.hog_detector import pyramid_levels
    from binpick.perception.hog_training import _hard_negatives

    cfg = HogConfig(min_window_px=64, max_window_px=96, pyramid_scale=1.5, hard_negative_score=-1.0,
                    max_hard_negatives_per_round=10_000)
    img = _finish(_background(np.random.default_rng(3), 160, 192), np.random.default_rng(4))
    part = np.array([[40.0, 30.0, 70.0, 70.0]])
    zero = np.zeros(cfg.blocks_per_window ** 2 * cfg.block_length)
    seen_free: set = set()
    seen_scene: set = set()
    n_free = len(_hard_negatives([(img, None)], zero, 0.0, seen_free, cfg))  # every window scores 0 > -1
    n_scene = len(_hard_negatives([(img, part)], zero, 0.0, seen_scene, cfg))
    assert 0 < n_scene < n_free
    scales = [(sx, sy) for sx, sy, _ in pyramid_levels(img, cfg)]
    for _, lv, wy, wx in seen_scene:
        sx, sy = scales[lv]
        box = np.array([wx * cfg.win_stride_px * sx, wy * cfg.win_stride_px * sy, 64 * sx, 64 * sy])
        assert box_iou(box, part)[0, 0] < cfg.scene_negative_iou
    assert any(box_iou(np.array([wx * 8 * scales[lv][0], wy * 8 * scales[lv][1], 64 * scales[lv][0],
                                 64 * scales[lv][1]]), part)[0, 0] >= 0.3 for _, lv, wy, wx in seen_free)


def test_save_load_round_trip_gives_identical_scores(trained, tmp_path):
    det = trained.detector
    path = save_detector(det, tmp_path / "hog.json")
    back = load_detector(path)
    assert back.config == det.config and back.bias == det.bias
    np.testing.assert_array_equal(back.weights, det.weights)
    img, _ = _scene(np.random.default_rng(5))
    a, b = detect(det, img), detect(back, img)
    np.testing.assert_array_equal(a.boxes, b.boxes)
    np.testing.assert_array_equal(a.scores, b.scores)
    (tmp_path / "bad.json").write_text('{"format": "something-else"}')
    with pytest.raises(DatasetError, match="not a binpick HOG detector"):
        load_detector(tmp_path / "bad.json")
    with pytest.raises(DatasetError, match="does not exist"):
        load_detector(tmp_path / "missing.json")


def _reference_hog(patch: np.ndarray) -> np.ndarray:
    """OpenCV's per-block HOG loop for one 64×64 window, written out pixel by pixel (its cell weights
    are the tent ``max(0, 1 - |(i + 0.5)/8 - 0.5 - t|)``, clipped at the block's edge)."""
    img = np.pad(patch.astype(np.float64), 1, mode="reflect")
    out = []
    for by in range(7):
        for bx in range(7):
            hist = np.zeros((2, 2, 9))
            for i in range(16):
                for j in range(16):
                    y, x = 8 * by + i + 1, 8 * bx + j + 1
                    dx, dy = img[y, x + 1] - img[y, x - 1], img[y + 1, x] - img[y - 1, x]
                    mag = math.hypot(dx, dy)
                    a = (math.atan2(dy, dx) % (2 * math.pi)) * 9 / math.pi - 0.5
                    h0 = math.floor(a)
                    frac = a - h0
                    gw = math.exp(-((i - 8) ** 2 + (j - 8) ** 2) / (2 * 4.0 ** 2))
                    cy, cx = (i + 0.5) / 8 - 0.5, (j + 0.5) / 8 - 0.5
                    for ty in (0, 1):
                        for tx in (0, 1):
                            wy, wx = max(0.0, 1 - abs(cy - ty)), max(0.0, 1 - abs(cx - tx))
                            hist[ty, tx, h0 % 9] += gw * wy * wx * mag * (1 - frac)
                            hist[ty, tx, (h0 + 1) % 9] += gw * wy * wx * mag * frac
            v = hist.ravel()
            v = np.minimum(v / (np.linalg.norm(v) + 3.6), 0.2)
            out.append(v / (np.linalg.norm(v) + 1e-3))
    return np.concatenate(out)


def test_hog_matches_the_per_pixel_algorithm():
    rng = np.random.default_rng(3)
    patch = _positive(rng)
    np.testing.assert_allclose(hog_descriptor(patch), _reference_hog(patch), atol=2e-5)
    assert hog_descriptor(patch).shape == (HogConfig().descriptor_size,) == (1764,)
    big = cv2.resize(patch, (96, 96), interpolation=cv2.INTER_LINEAR)
    assert hog_descriptor(big).shape == (1764,)  # resized to the window first


def test_config_and_input_errors():
    with pytest.raises(ConfigError, match="inconsistent"):
        HogConfig(win_stride_px=12)
    with pytest.raises(ConfigError, match="pyramid_scale"):
        HogConfig(pyramid_scale=1.0)
    with pytest.raises(ImageError, match="uint8"):
        hog_descriptor(np.zeros((64, 64), np.float32))
    with pytest.raises(DatasetError, match="positive patches and negative images"):
        train_detector([], [np.zeros((64, 64), np.uint8)])
    with pytest.raises(DatasetError, match="no window"):
        train_detector([np.zeros((64, 64), np.uint8)], [np.zeros((50, 80), np.uint8)])
