"""The Mask R-CNN training loop on a tiny capture folder: outputs, resume, flips, schedule, config."""

import json

import cv2
import numpy as np
import pytest
import torch
from safetensors.torch import load_file

import binpick.training.mask_rcnn_training as mrt
from binpick.errors import ConfigError
from binpick.models import load_model
from binpick.perception.mask_ap import instances_from_ids
from binpick.training.mask_rcnn_training import (
    MaskRCNNTrainConfig,
    lr_factor,
    train_mask_rcnn,
)

SMALL = {"widths": [4, 4, 8, 8], "fpn_channels": 8, "box_head_dim": 16, "mask_head_channels": [8],
         "rois_per_image": 32, "anchor_sizes": [[8], [16], [32], [64], [128]]}


@pytest.fixture(scope="module")
def captures(tmp_path_factory):
    """Five 64×80 'bins' of 1–3 coloured rectangles, written as `binpick bins capture` writes them."""
    root = tmp_path_factory.mktemp("captures")
    (root / "images").mkdir()
    (root / "instances").mkdir()
    rng = np.random.default_rng(0)
    lines = []
    for i in range(5):
        rgb = np.full((64, 80, 3), 40, np.uint8)
        ids, classes = np.zeros((64, 80), np.uint16), {}
        for k in range(1, int(rng.integers(1, 4)) + 1):
            x, y = 4 + 24 * (k - 1), int(rng.integers(4, 30))
            ids[y:y + 20, x:x + 18] = k
            classes[str(k)] = int(rng.integers(1, 3))
            rgb[ids == k] = (200, 60, 60) if classes[str(k)] == 1 else (60, 200, 60)
        cv2.imwrite(str(root / "images" / f"{i:06d}.png"), rgb[..., ::-1])
        cv2.imwrite(str(root / "instances" / f"{i:06d}.png"), ids)
        lines.append(json.dumps({"file": f"images/{i:06d}.png", "instances": f"instances/{i:06d}.png",
                                 "instance_class": classes}))
    (root / "labels.jsonl").write_text("\n".join(lines) + "\n")
    (root / "manifest.json").write_text(json.dumps({"complete": True, "fingerprint": "rects", "n_object_classes": 2,
                                                    "classes_by_part": {"cuboid": 1, "octagonal_prism": 2}}))
    return root


def _cfg(**kw):
    return MaskRCNNTrainConfig(**{"epochs": 2, "batch_size": 2, "input_size": (80, 64), "val_fraction": 0.2,
                                  "warmup_steps": 2, "model_kwargs": SMALL, **kw})


def test_run_writes_every_output(captures, tmp_path):
    m = train_mask_rcnn(captures, tmp_path, _cfg(), progress=False)
    for f in ("model.safetensors", "model.json", "checkpoint.pt", "history.json", "train_config.json",
              "metrics.json"):
        assert (tmp_path / f).is_file(), f
    assert not (tmp_path / "model.onnx").exists()
    assert m["epochs_run"] == 2 and m["n_train"] == 4 and m["n_val"] == 1 and m["metric"] == "val_segm_ap"
    assert set(m["best"]) >= {"val_loss", "val_bbox_ap", "val_bbox_ap50", "val_segm_ap", "val_segm_ap75"}
    assert m["step_seconds"] > 0 and m["params"] > 0
    model = load_model(tmp_path)
    assert model.config["num_classes"] == 3 and (model.config["min_size"], model.config["max_size"]) == (64, 80)
    saved = json.loads((tmp_path / "train_config.json").read_text())
    assert MaskRCNNTrainConfig.from_dict(saved["config"]) == _cfg()
    assert saved["model_kwargs"] == model.config and saved["n_train_instances"] > 0


def test_resume_continues_from_the_saved_epoch(captures, tmp_path, monkeypatch):
    cfg = _cfg()
    train_mask_rcnn(captures, tmp_path / "a", cfg, progress=False)
    real_save = mrt.save_checkpoint

    def save_then_die(path, state):
        real_save(path, state)
        raise KeyboardInterrupt

    monkeypatch.setattr(mrt, "save_checkpoint", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_mask_rcnn(captures, tmp_path / "b", cfg, progress=False)
    monkeypatch.setattr(mrt, "save_checkpoint", real_save)
    resumed = train_mask_rcnn(captures, tmp_path / "b", cfg, progress=False)
    assert resumed["epochs_run"] == 2
    history_a = json.loads((tmp_path / "a" / "history.json").read_text())
    history_b = json.loads((tmp_path / "b" / "history.json").read_text())
    assert [r["train_loss"] for r in history_a] == pytest.approx([r["train_loss"] for r in history_b], rel=1e-5)
    a, b = load_file(tmp_path / "a" / "model.safetensors"), load_file(tmp_path / "b" / "model.safetensors")
    for k in a:  # batch order, flips and RoI sampling are seeded per epoch: the resumed run is the straight run
        torch.testing.assert_close(a[k], b[k], rtol=1e-5, atol=1e-6)


def test_resume_refuses_other_settings(captures, tmp_path):
    train_mask_rcnn(captures, tmp_path, _cfg(epochs=1), progress=False)
    with pytest.raises(ConfigError, match="lr"):
        train_mask_rcnn(captures, tmp_path, _cfg(epochs=1, lr=0.5), progress=False)
    train_mask_rcnn(captures, tmp_path, _cfg(epochs=1, threads=2), progress=False)  # threads do not matter


def test_flips_move_boxes_with_masks():
    ids = np.zeros((20, 30), np.int32)
    ids[2:7, 3:12] = 1
    ids[10:18, 20:29] = 2
    t = mrt._target_tensors(instances_from_ids(ids, {1: 1, 2: 2}, min_pixels=1))
    image = torch.rand(3, 20, 30)
    for h, v in ((True, False), (False, True), (True, True)):
        img, flipped = mrt._flip(image, t, h, v)
        again = instances_from_ids((flipped["masks"].numpy() * np.array([1, 2])[:, None, None]).sum(0),
                                   {1: 1, 2: 2}, min_pixels=1)
        np.testing.assert_array_equal(flipped["boxes"].numpy(), again.boxes)
        dims = [d for d, f in ((2, h), (1, v)) if f]
        assert torch.equal(img, image.flip(dims))


def test_lr_schedule():
    cfg = MaskRCNNTrainConfig(warmup_steps=10, schedule="step")
    assert lr_factor(0, 90, cfg) == pytest.approx(0.1) and lr_factor(10, 90, cfg) == 1.0
    assert lr_factor(60, 90, cfg) == pytest.approx(0.1) and lr_factor(80, 90, cfg) == pytest.approx(0.01)
    cos = MaskRCNNTrainConfig(warmup_steps=0, schedule="cosine", min_lr_ratio=0.0)
    assert lr_factor(0, 100, cos) == 1.0 and lr_factor(50, 100, cos) == pytest.approx(0.5)


def test_config_checks_and_round_trip():
    cfg = MaskRCNNTrainConfig(model_kwargs={"anchor_sizes": ((8,), (16,), (32,), (64,), (128,))})
    d = cfg.to_dict()
    assert json.loads(json.dumps(d)) == d and MaskRCNNTrainConfig.from_dict(d).to_dict() == d
    for bad in ({"optimizer": "lbfgs"}, {"epochs": 0}, {"input_size": (16, 16)}, {"model_kwargs": {"num_classes": 4}},
                {"val_fraction": 1.0}):
        with pytest.raises(ConfigError):
            MaskRCNNTrainConfig(**bad)
    with pytest.raises(ConfigError, match="unknown"):
        MaskRCNNTrainConfig.from_dict({"epoch": 3})
