"""Run-time grasp choice: per-angle probabilities through the Predictor, and the sample → crop → score → best path."""

import numpy as np
import pytest
import torch

from binpick.errors import ConfigError, ImageError, StepHint
from binpick.models import Predictor, build_model, export_onnx, save_model, to_input
from binpick.perception.grasp_angles import best_grasp
from binpick.perception.grasp_patches import crop_patches, sample_grasp_points
from binpick.perception.grasp_scoring import (
    choose_grasp,
    infer_sampling_method,
    score_patches,
    sigmoid,
)

SIZE = 64


@pytest.fixture(scope="module")
def grasp_model(tmp_path_factory):
    torch.manual_seed(0)
    model = build_model("grasp", input_size=SIZE, conv_widths=[4, 8, 8, 8, 8], fc_widths=[16, 8]).eval()
    d = tmp_path_factory.mktemp("grasp")
    save_model(model, d, (3, SIZE, SIZE))
    export_onnx(model, d / "model.onnx", (3, SIZE, SIZE))
    return model, Predictor.load(d, threads=1)


def _patches(n, size=SIZE, seed=0):
    return np.random.default_rng(seed).integers(0, 256, (n, size, size, 3), dtype=np.uint8)


def test_scores_are_the_sigmoid_of_the_network_logits(grasp_model):
    model, pred = grasp_model
    p = _patches(5)
    got = score_patches(pred, p)
    with torch.no_grad():
        want = torch.sigmoid(model(torch.from_numpy(to_input(list(p))))).double().numpy()
    assert got.shape == (5, 18) and got.dtype == np.float64
    np.testing.assert_allclose(got, want, atol=1e-5)
    np.testing.assert_allclose(score_patches(pred, p, batch_size=2), got, atol=1e-6)  # batching changes nothing


def test_patches_of_another_size_are_resized_as_at_training(grasp_model):
    _, pred = grasp_model
    p = _patches(3, size=40)
    got = score_patches(pred, p)
    np.testing.assert_allclose(got, sigmoid(pred(pred.prepare(list(p)))), atol=1e-6)
    assert score_patches(pred, np.zeros((0, 40, 40, 3), np.uint8)).shape == (0, 18)


def test_sigmoid_is_stable():
    np.testing.assert_allclose(sigmoid(np.array([-1000.0, 0.0, 1000.0])), [0.0, 0.5, 1.0])


def test_scoring_refuses_other_models_and_bad_patches(grasp_model, tmp_path):
    _, pred = grasp_model
    with pytest.raises(ImageError):
        score_patches(pred, _patches(2).astype(np.float32))
    with pytest.raises(ImageError):
        score_patches(pred, _patches(2)[:, :, :10])
    occ = build_model("occlusion", input_size=16, filters=[4, 8]).eval()
    save_model(occ, tmp_path, (3, 16, 16))
    export_onnx(occ, tmp_path / "model.onnx", (3, 16, 16))
    with pytest.raises(ConfigError, match="trained as the grasp kind") as e:
        score_patches(Predictor.load(tmp_path), _patches(1, 16))
    assert e.value.hint == StepHint("train", (("kind", "grasp"),))


def _scene(seed=0):
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    mask = np.zeros((120, 160), np.uint8)
    mask[40:70, 50:120] = 1
    return image, mask


@pytest.mark.parametrize("method", ["contour", "box", "image"])
def test_choose_grasp_composes_sample_crop_score_best(grasp_model, method):
    _, pred = grasp_model
    image, mask = _scene()
    box = (50.0, 40.0, 70.0, 30.0)
    region = {"contour": mask, "box": box, "image": None}[method]
    choice = choose_grasp(image, region, None, 30, np.random.default_rng(4), pred, patch_px=48)
    pts = sample_grasp_points(method, 30, np.random.default_rng(4), image.shape,
                              box=box if method == "box" else None, mask=mask if method == "contour" else None)
    want = best_grasp(score_patches(pred, crop_patches(image, pts, 48)), pts)
    assert choice == want
    if method == "contour":
        assert mask[int(choice.uv_px[1]), int(choice.uv_px[0])]


def test_choose_grasp_defaults_to_the_networks_patch_size(grasp_model):
    _, pred = grasp_model
    image, mask = _scene(1)
    a = choose_grasp(image, mask, "contour", 20, np.random.default_rng(0), pred)
    b = choose_grasp(image, mask, "contour", 20, np.random.default_rng(0), pred, patch_px=SIZE)
    assert a == b


def test_sampling_method_follows_the_region():
    assert infer_sampling_method(None) == "image"
    assert infer_sampling_method((1, 2, 3, 4)) == "box"
    assert infer_sampling_method(np.zeros((5, 6))) == "contour"
    with pytest.raises(ConfigError):
        infer_sampling_method(np.zeros((2, 3, 4)))
