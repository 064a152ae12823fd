"""Exposure normalisation: a global gain on the input does not change what the networks answer."""

import numpy as np
import pytest
import torch

from binpick.models import build_model
from binpick.models.exposure import EXPOSURE_MEAN, normalize_exposure


def test_normalize_exposure_sets_the_mean_per_image():
    x = torch.rand(3, 3, 8, 10) * torch.tensor([0.1, 0.5, 1.0]).view(3, 1, 1, 1)
    y = normalize_exposure(x)
    assert torch.allclose(y.mean(dim=(1, 2, 3)), torch.full((3,), EXPOSURE_MEAN), atol=1e-6)
    assert torch.equal(normalize_exposure(torch.zeros(1, 3, 4, 4)), torch.zeros(1, 3, 4, 4))
    with pytest.raises(ValueError, match="B, C, H, W"):
        normalize_exposure(torch.rand(3, 4, 4))


@pytest.mark.parametrize("name, kwargs, shape", [
    ("locator", {"input_size": 64}, (3, 64, 64)),
    ("segmenter", {"n_classes": 2, "base_filters": 4, "depth": 3}, (3, 16, 24)),
])
def test_a_darker_scene_gives_the_same_answer_with_exposure_norm(name, kwargs, shape):
    torch.manual_seed(0)
    x = torch.from_numpy(np.random.default_rng(0).random((2, *shape), dtype=np.float32)) * 0.8
    on = build_model(name, **kwargs, exposure_norm=True).eval()
    off = build_model(name, **kwargs).eval()
    off.load_state_dict(on.state_dict())
    with torch.no_grad():
        assert torch.allclose(on(x), on(x * 0.2), atol=1e-5)  # weak light: the scene five times darker
        assert not torch.allclose(off(x), off(x * 0.2), atol=1e-3)
    assert on.config["exposure_norm"] and not off.config["exposure_norm"]
