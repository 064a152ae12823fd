"""ROI extraction: the part cut out of its photo by background difference + GrabCut."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from binpick.errors import ImageError
from binpick.synth.roi import extract_roi, extract_roi_from_files, load_cutout, segment_part

H, W = 360, 480


def _scene(seed: int, gain: float = 1.04) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(photo, background, true mask): a textured blob on a noisy, patterned background, lighting changed."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    bg = np.dstack([120 + 40 * np.sin(xx / 60) + 20 * np.cos(yy / 45), 110 + 30 * np.cos(xx / 35 + yy / 80),
                    100 + 25 * np.sin(yy / 30)]) + rng.normal(0, 6, (H, W, 3))
    mask = np.zeros((H, W), np.uint8)
    ang = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    r = 70 * (1 + 0.25 * np.sin(3 * ang + seed) + 0.08 * rng.normal(size=40))
    cx, cy = W * 0.45, H * 0.5
    cv2.fillPoly(mask, [np.column_stack([cx + 1.2 * r * np.cos(ang), cy + r * np.sin(ang)]).astype(np.int32)], 1)
    cv2.circle(mask, (int(cx + 80), int(cy - 50)), 30, 1, -1)
    truth = mask.astype(bool)
    part = np.dstack([60 + 50 * (np.sin(xx / 7) > 0), 140 + 30 * np.cos(yy / 9),
                      200 - 40 * (((xx // 12) + (yy // 12)) % 2)]) + rng.normal(0, 8, (H, W, 3))
    photo = np.where(truth[..., None], part, bg)
    light = gain * (1 + 0.02 * (xx / W - 0.5))[..., None]  # a few % brighter, slightly uneven
    photo = photo * light + rng.normal(0, 3, (H, W, 3))
    background = bg + rng.normal(0, 3, (H, W, 3))
    u8 = lambda a: np.clip(np.round(a), 0, 255).astype(np.uint8)  # noqa: E731
    return u8(photo), u8(background), truth


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return np.count_nonzero(a & b) / np.count_nonzero(a | b)


@pytest.mark.parametrize("seed,gain", [(0, 1.04), (1, 0.96), (2, 1.03)])
def test_mask_iou_and_cutout(seed, gain):
    photo, background, truth = _scene(seed, gain)
    mask = segment_part(photo, background)
    iou = _iou(mask, truth)
    iou0 = _iou(segment_part(photo, background, grabcut_iterations=0), truth)
    print(f"ROI seed {seed} gain {gain}: IoU {iou:.4f} (without GrabCut {iou0:.4f})")
    assert mask.shape == (H, W) and iou >= 0.95
    rgba = extract_roi(photo, background, margin_px=4)
    ys, xs = np.nonzero(mask)
    assert rgba.dtype == np.uint8 and rgba.shape == (ys.max() - ys.min() + 9, xs.max() - xs.min() + 9, 4)
    y0, x0 = ys.min() - 4, xs.min() - 4
    crop = mask[y0:y0 + rgba.shape[0], x0:x0 + rgba.shape[1]]
    assert np.array_equal(rgba[..., 3] == 255, crop) and set(np.unique(rgba[..., 3])) <= {0, 255}
    assert np.array_equal(rgba[..., :3], photo[y0:y0 + rgba.shape[0], x0:x0 + rgba.shape[1]])


def test_rgba_input_is_taken_as_is(tmp_path):
    rng = np.random.default_rng(4)
    rgba = rng.integers(0, 256, (50, 60, 4), dtype=np.uint8)
    rgba[..., 3] = 0
    rgba[10:40, 15:45, 3] = 255
    assert extract_roi(rgba, np.zeros((50, 60, 3), np.uint8)) is rgba
    path = tmp_path / "cutout.png"
    cv2.imwrite(str(path), cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA))
    assert np.array_equal(load_cutout(path), rgba)
    assert np.array_equal(extract_roi_from_files(path), rgba)  # no background needed
    opaque = tmp_path / "opaque.png"
    cv2.imwrite(str(opaque), np.dstack([rgba[..., :3], np.full((50, 60), 255, np.uint8)]))
    with pytest.raises(ImageError, match="all-opaque alpha channel"):
        load_cutout(opaque)


def test_from_files_and_errors(tmp_path):
    photo, background, truth = _scene(0)
    p, b = tmp_path / "part.png", tmp_path / "bg.png"
    cv2.imwrite(str(p), photo[..., ::-1])
    cv2.imwrite(str(b), background[..., ::-1])
    rgba = extract_roi_from_files(p, b)
    assert rgba.shape[2] == 4 and abs(np.count_nonzero(rgba[..., 3]) / np.count_nonzero(truth) - 1) < 0.05

    with pytest.raises(ImageError, match=r"cannot read .*nope\.png: no such file"):
        extract_roi_from_files(tmp_path / "nope.png", b)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"garbage")
    with pytest.raises(ImageError, match="not an image OpenCV can decode"):
        extract_roi_from_files(p, junk)
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), background[:200, :300, ::-1])
    with pytest.raises(ImageError, match=r"is 480x360 but .*small\.png is 300x200"):
        extract_roi_from_files(p, small)
    with pytest.raises(ImageError, match="no transparency; pass the background photo"):
        extract_roi_from_files(p)
    same = tmp_path / "same.png"
    cv2.imwrite(str(same), np.clip(background.astype(float) * 1.03, 0, 255).astype(np.uint8)[..., ::-1])
    with pytest.raises(ImageError, match="no part found"):
        extract_roi_from_files(same, b)
    other = tmp_path / "other.png"
    cv2.imwrite(str(other), np.clip(255.0 - background, 0, 255).astype(np.uint8))
    with pytest.raises(ImageError, match="fills the whole"):
        extract_roi_from_files(other, b)
