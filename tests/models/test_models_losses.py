"""Balanced cross-entropy (seed 000 eq 16–18) against a hand computation."""

import math

import pytest
import torch

from binpick.models.losses import alpha_from_areas, balanced_cross_entropy, mse_loss


def test_alpha_is_eq_18():
    # a 10×10-px part on a 40×30-px background image: α = 1200 / (100 + 1200)
    assert alpha_from_areas(100, 1200) == pytest.approx(1200 / 1300)
    assert alpha_from_areas(0, 50) == 1.0
    with pytest.raises(ValueError):
        alpha_from_areas(1, 0)


def test_balanced_cross_entropy_by_hand():
    # one image of 1×3 pixels, two classes; logits chosen so the softmax is easy to write down
    logits = torch.tensor([[[[0.0, 2.0, -1.0]], [[1.0, 0.0, 0.5]]]])  # (B=1, C=2, H=1, W=3)
    target = torch.tensor([[[1, 0, 1]]])
    alpha = 0.8
    p1 = [1 / (1 + math.exp(-(a1 - a0))) for a0, a1 in ((0.0, 1.0), (2.0, 0.0), (-1.0, 0.5))]  # ŷ = P(object)
    y = [1, 0, 1]
    hand = -sum(alpha * yi * math.log(pi) + (1 - alpha) * (1 - yi) * math.log(1 - pi) for yi, pi in zip(y, p1)) / 3
    assert float(balanced_cross_entropy(logits, target, alpha)) == pytest.approx(hand, rel=1e-6)


def test_half_alpha_is_half_the_plain_cross_entropy():
    logits = torch.randn(2, 3, 4, 5, generator=torch.Generator().manual_seed(0))
    target = torch.randint(0, 3, (2, 4, 5), generator=torch.Generator().manual_seed(1))
    plain = torch.nn.functional.cross_entropy(logits, target)
    assert float(balanced_cross_entropy(logits, target, 0.5)) == pytest.approx(0.5 * float(plain), rel=1e-6)


def test_mse_is_eq_14():
    assert float(mse_loss(torch.tensor([[0.5, 0.5]]), torch.tensor([[0.0, 1.0]]))) == pytest.approx(0.25)
