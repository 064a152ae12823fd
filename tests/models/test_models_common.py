"""Every registered model passes the same checks: shapes, gradients, storage round trip, ONNX parity."""

import json

import numpy as np
import pytest
import torch

from binpick.errors import UnknownNameError
from binpick.models import (
    Predictor,
    build_model,
    cfn_param_count,
    export_onnx,
    load_model,
    save_model,
)
from binpick.models.registry import model_names

# Small but valid constructor kwargs and input shape (C, H, W) for each registered model.
CASES = {
    "locator": ({"input_size": 64, "exposure_norm": True}, (3, 64, 64)),
    "segmenter": ({"n_classes": 3, "base_filters": 4, "depth": 3, "exposure_norm": True}, (3, 16, 24)),
    "unet": ({"n_classes": 5, "base_filters": 4, "depth": 3, "batch_norm": True}, (3, 16, 24)),
    "normal": ({"input_size": 16, "filters": [4, 4, 8]}, (3, 16, 16)),
    "position": ({"input_size": 16, "filters": [4, 4, 8], "out_offset": [40.0, 0.5, 0.5],
                  "out_scale": [5.0, 0.1, 0.1]}, (3, 16, 16)),
    "occlusion": ({"input_size": 16, "filters": [4, 8]}, (3, 16, 16)),
    "grasp": ({"input_size": 64, "conv_widths": [4, 8, 8, 8, 8], "fc_widths": [16, 8]}, (3, 64, 64)),
    "mask_rcnn": ({"num_classes": 3, "min_size": 32, "max_size": 48, "widths": [4, 4, 8, 8], "fpn_channels": 8,
                   "box_head_dim": 16, "mask_head_channels": [8]}, (3, 32, 48)),
}

# torchvision-style detectors: a list of images in, per-image dicts out, the loss dict only with targets.
# The storage round trip below applies; forward/backward with targets is in test_models_mask_rcnn.py, and
# they have no ONNX export (data-dependent detection post-processing) nor tensor Predictor.
DETECTORS = {"mask_rcnn": "tests/models/test_models_mask_rcnn.py"}


def test_every_registered_model_has_a_test_case():
    assert sorted(CASES) == model_names()


def _expected_shape(name, model, batch, shape):
    if name in ("normal", "position"):
        return (batch, model.config["out_dim"])
    if name == "occlusion":
        return (batch, model.config["n_classes"])
    if name == "grasp":
        return (batch, model.config["n_outputs"])
    return (batch, 2) if name == "locator" else (batch, model.config["n_classes"], shape[1], shape[2])


@pytest.mark.parametrize("name", model_names())
class TestModel:
    def _model(self, name):
        torch.manual_seed(0)
        kwargs, shape = CASES[name]
        return build_model(name, **kwargs), kwargs, shape

    def _x(self, shape, batch=2):
        return torch.from_numpy(np.random.default_rng(1).random((batch, *shape), dtype=np.float32))

    def test_forward_backward_and_shapes(self, name):
        if name in DETECTORS:
            pytest.skip(f"a detector trains on targets: see {DETECTORS[name]}")
        model, _, shape = self._model(name)
        x = self._x(shape)
        out = model(x)
        assert out.shape == _expected_shape(name, model, 2, shape)
        if name == "locator":
            assert out.min() >= 0 and out.max() <= 1  # sigmoid (m, n)
        out.square().mean().backward()
        for pname, p in model.named_parameters():
            assert p.grad is not None and torch.isfinite(p.grad).all(), pname

    def test_save_load_round_trip_is_bit_exact(self, name, tmp_path):
        model, kwargs, shape = self._model(name)
        model.eval()
        save_model(model, tmp_path, shape)
        info = json.loads((tmp_path / "model.json").read_text())
        assert info["name"] == name and info["kwargs"] == model.config
        assert all(info["kwargs"][k] == v for k, v in kwargs.items())
        assert info["binpick_version"] and info["input_shape"] == list(shape)
        loaded = load_model(tmp_path)
        x = self._x(shape)
        with torch.no_grad():
            if name in DETECTORS:
                for a, b in zip(model(list(x)), loaded(list(x)), strict=True):
                    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
            else:
                assert torch.equal(model(x), loaded(x))

    def test_onnx_matches_torch(self, name, tmp_path):
        if name in DETECTORS:
            pytest.skip("detectors are not exported to ONNX (see binpick.models.mask_rcnn)")
        import onnxruntime as ort

        model, _, shape = self._model(name)
        model.eval()
        path = export_onnx(model, tmp_path / "model.onnx", shape)
        x = self._x(shape, batch=3)  # the batch axis is dynamic
        got = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {"input": x.numpy()})[0]
        with torch.no_grad():
            want = model(x).numpy()
        np.testing.assert_allclose(got, want, atol=1e-4, rtol=0)

    def test_predictor_backends_agree(self, name, tmp_path):
        if name in DETECTORS:
            pytest.skip("detectors run through binpick.perception.mask_ap.predict_instances, not Predictor")
        model, _, shape = self._model(name)
        save_model(model.eval(), tmp_path, shape)
        export_onnx(model, tmp_path / "model.onnx", shape)
        x = self._x(shape).numpy()
        onnx, tch = Predictor.load(tmp_path, threads=1), Predictor.load(tmp_path, backend="torch")
        assert onnx.backend == "onnx" and tch.backend == "torch"
        a, b = onnx(x), tch(x)
        np.testing.assert_allclose(a, b, atol=1e-4, rtol=0)
        assert a.shape == _expected_shape(name, model, 2, shape)
        if name in ("segmenter", "unet"):
            np.testing.assert_allclose(a.sum(axis=1), 1.0, atol=1e-5)  # class probabilities
        assert onnx.input_shape == shape
        img = np.zeros((shape[1] * 2, shape[2] * 2, 3), np.uint8)
        assert onnx.prepare(img).shape == (1, *shape)


def test_unknown_model_lists_the_valid_names():
    with pytest.raises(UnknownNameError, match="locator.*segmenter"):
        build_model("resnet")


def test_cfn_parameter_count_follows_the_text():
    # the paper prints 105,499; the layers its text describes have 7,058 (see CFNLocator's docstring)
    assert cfn_param_count() == 7058
    assert sum(p.numel() for p in build_model("locator").parameters()) == 7058
    assert sum(p.numel() for p in build_model("locator", input_size=128).parameters()) == cfn_param_count(128)


def test_unet_accepts_multiples_of_its_depth():
    model = build_model("segmenter")
    assert model(torch.zeros(1, 3, 72, 96)).shape == (1, 2, 72, 96)


def test_ronneberger_unet_matches_the_papers_parameter_count():
    # seed 002 Table 1: 1,941,173 trainable parameters (Keras U-Net, 16 base filters, 5 classes)
    assert sum(p.numel() for p in build_model("unet", base_filters=16).parameters()) == 1_941_173
    model = build_model("unet")
    assert model(torch.zeros(1, 3, 224, 288)).shape == (1, 5, 224, 288)
