"""Letterboxing images of any size into the network input, and the U-Net's output back to each image."""

import numpy as np
import pytest

from binpick.errors import ImageError, UnknownNameError
from binpick.models.predictor import resize_image, resize_mask
from binpick.perception.letterbox import letterbox, letterbox_image, letterbox_labels, unletterbox
from binpick.perception.unet_probabilities import class_probabilities


def test_the_input_aspect_is_the_plain_resize():
    box = letterbox((576, 448), (288, 224))
    assert box.content_wh == (288, 224) and box.offset_xy == (0, 0) and box.scale == 0.5
    rgb = np.random.default_rng(0).integers(0, 255, (448, 576, 3), dtype=np.uint8)
    np.testing.assert_array_equal(letterbox_image(rgb, box), resize_image(rgb, (288, 224)))
    ids = (rgb[..., 0] // 50).astype(np.uint8)
    np.testing.assert_array_equal(letterbox_labels(ids, box), resize_mask(ids, (288, 224)))


@pytest.mark.parametrize("src", [(640, 352), (1877, 1408), (300, 900)])
def test_a_wide_or_tall_image_is_padded_and_comes_back(src):
    box = letterbox(src, (128, 96))
    w, h = box.content_wh
    assert (w == 128 or h == 96) and w <= 128 and h <= 96
    assert abs(w / h - src[0] / src[1]) < 0.05 * src[0] / src[1]
    ids = np.zeros(src[::-1], np.uint8)
    ids[src[1] // 4: src[1] // 2, src[0] // 3: 2 * src[0] // 3] = 3
    small = letterbox_labels(ids, box)
    assert small.shape == (96, 128)
    u0, v0 = box.offset_xy
    assert not small[:v0].any() and not small[:, :u0].any()  # the padding is background
    one_hot = (small[..., None] == np.arange(4)).astype(np.float32)
    back = unletterbox(one_hot, box).argmax(axis=2)
    assert back.shape == ids.shape and (back == ids).mean() > 0.98


def test_bad_sizes_are_image_errors():
    with pytest.raises(ImageError):
        letterbox((0, 10), (8, 8))
    with pytest.raises(ImageError):
        letterbox_image(np.zeros((10, 12, 3), np.uint8), letterbox((10, 12), (8, 8)))


class _Model:
    """A 'network' that gives class 1 where the input is bright, at its own input size."""

    input_size = (64, 48)

    def __call__(self, x):
        assert x.shape == (1, 3, 48, 64)
        p1 = (x[:, :1] > 0.5).astype(np.float32)
        return np.concatenate([1 - p1, p1], axis=1).astype(np.float32)


@pytest.mark.parametrize("resize", ["letterbox", "stretch"])
def test_class_probabilities_at_the_images_own_size(resize):
    rgb = np.zeros((200, 420, 3), np.uint8)
    rgb[50:150, 100:300] = 255
    probs = class_probabilities(_Model(), rgb, resize)
    assert probs.shape == (200, 420, 2)
    bright = probs.argmax(axis=2) == 1
    assert (bright == (rgb[..., 0] > 0)).mean() > 0.97
    with pytest.raises(UnknownNameError):
        class_probabilities(_Model(), rgb, "crop")
