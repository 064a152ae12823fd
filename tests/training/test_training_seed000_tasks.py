"""Seed 000's training kinds: re-exposure augmentation and the segmenter's operating cut on validation."""

import pytest
import torch

from binpick.errors import ConfigError
from binpick.training import TrainConfig, default_train_config
from binpick.training.tasks import FOREGROUND_THRESHOLDS, foreground_metrics, foreground_probability, re_expose


def test_re_expose_scales_a_share_of_the_images_to_the_drawn_mean_and_quantises():
    x = torch.rand(400, 3, 4, 4) * 0.8 + 0.1
    cfg = TrainConfig(exposure_share=0.5, exposure_mean=(0.03, 0.06))
    y = re_expose(x, torch.Generator().manual_seed(0), cfg)
    changed = ~torch.isclose(y, x).all(dim=(1, 2, 3))
    assert 0.4 < changed.float().mean() < 0.6
    means = y[changed].mean(dim=(1, 2, 3))
    assert means.min() >= 0.03 - 0.005 and means.max() <= 0.06 + 0.005  # within a quantisation step
    assert torch.equal(torch.round(y[changed] * 255), y[changed] * 255)  # 8-bit levels
    assert torch.equal(y[~changed], x[~changed])
    assert torch.equal(re_expose(x, torch.Generator().manual_seed(0), TrainConfig()), x)  # share 0: off


def test_exposure_settings_are_checked():
    with pytest.raises(ConfigError, match="exposure_share"):
        TrainConfig(exposure_share=1.5)
    with pytest.raises(ConfigError, match="exposure_mean"):
        TrainConfig(exposure_mean=(0.3, 0.1))
    for kind in ("locator", "segmenter"):
        assert default_train_config(kind).exposure_norm and default_train_config(kind).exposure_share > 0


def test_foreground_metrics_pick_the_cut_with_the_best_f1():
    # 10 object pixels scored 0.96, 10 background pixels scored 0.92 (the balanced loss's over-confident
    # background), 80 background pixels at 0.1: only a cut in [0.92, 0.96) separates them.
    prob = torch.tensor([0.96] * 10 + [0.92] * 10 + [0.1] * 80).view(1, 10, 10)
    target = torch.tensor([1] * 10 + [0] * 90).view(1, 10, 10)
    m = foreground_metrics(prob, target, TrainConfig())
    assert m["threshold"] == 0.93 and m["foreground_f1"] == 1.0 and m["foreground_iou"] == 1.0
    # at the argmax cut (0.5) the 10 false pixels count: F1 = 2·10 / (2·10 + 10)
    at_half = foreground_metrics(prob.clamp(max=0.6), target, TrainConfig())
    assert at_half["threshold"] in FOREGROUND_THRESHOLDS and at_half["foreground_f1"] == pytest.approx(20 / 30)


def test_foreground_probability_is_one_minus_background():
    logits = torch.tensor([[[[2.0]], [[0.0]], [[1.0]]]])  # (1, 3, 1, 1)
    p = torch.softmax(logits, dim=1)
    assert foreground_probability(logits).item() == pytest.approx(1 - p[0, 0, 0, 0].item())
