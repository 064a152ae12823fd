"""Mask R-CNN (seed 003 §III-A): training and eval interfaces, storage, no downloads, a tiny overfit."""

import json

import numpy as np
import pytest
import torch

from binpick.errors import UnknownNameError
from binpick.models import build_mask_rcnn, build_model, load_model, save_model
from binpick.models.mask_rcnn import MaskRCNNSegmenter
from binpick.models.registry import model_name
from binpick.perception.mask_ap import coco_ap, instances_from_ids, predict_instances

LOSSES = {"loss_classifier", "loss_box_reg", "loss_mask", "loss_objectness", "loss_rpn_box_reg"}
# a narrow model: the interface is the same as the default one's, and a step takes a fraction of the time
SMALL = {"widths": [8, 8, 16, 16], "fpn_channels": 16, "box_head_dim": 32, "mask_head_channels": [16, 16],
         "rois_per_image": 64}


@pytest.fixture(autouse=True)
def one_thread():
    # `make test` runs two pytest workers on two cores: a second torch thread each only adds contention
    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(prev)


def rect_scene(rng, h, w, n_max=3):
    """A noisy grey image with 1..n_max non-overlapping coloured rectangles (class 1 red, class 2 green)."""
    img = np.full((h, w, 3), 60, np.uint8) + rng.integers(0, 20, (h, w, 3), dtype=np.uint8)
    ids, classes = np.zeros((h, w), np.int32), {}
    for k in range(1, int(rng.integers(1, n_max + 1)) + 1):
        for _ in range(50):
            rw, rh = (int(v) for v in rng.integers(18, 45, 2))
            x, y = int(rng.integers(4, w - 4 - rw)), int(rng.integers(4, h - 4 - rh))
            if not ids[y - 2:y + rh + 2, x - 2:x + rw + 2].any():
                break
        classes[k] = int(rng.integers(1, 3))
        ids[y:y + rh, x:x + rw] = k
        img[y:y + rh, x:x + rw] = (220, 80, 60) if classes[k] == 1 else (60, 200, 90)
    return img, instances_from_ids(ids, classes)


def as_inputs(scenes):
    xs = [torch.from_numpy(im).permute(2, 0, 1).float() / 255 for im, _ in scenes]
    ys = [{"boxes": torch.from_numpy(t.boxes), "labels": torch.from_numpy(t.labels),
           "masks": torch.from_numpy(t.masks).to(torch.uint8)} for _, t in scenes]
    return xs, ys


def _model(**kw):
    torch.manual_seed(0)
    return build_mask_rcnn(3, min_size=96, max_size=128, **{**SMALL, **kw})


def test_training_forward_gives_the_five_losses_and_gradients_everywhere():
    xs, ys = as_inputs([rect_scene(np.random.default_rng(s), 96, 128) for s in (0, 1)])
    model = _model().train()
    losses = model(xs, ys)
    assert set(losses) == LOSSES and all(torch.isfinite(v) and v > 0 for v in losses.values())
    sum(losses.values()).backward()
    for part in (model.backbone.body, model.backbone.fpn, model.rpn, model.roi_heads.box_head,
                 model.roi_heads.box_predictor, model.roi_heads.mask_head, model.roi_heads.mask_predictor):
        grads = [p.grad for p in part.parameters()]
        assert grads and all(g is not None and torch.isfinite(g).all() for g in grads), type(part).__name__


def test_eval_output_format_at_the_input_size():
    model = _model().eval()
    model.roi_heads.score_thresh = 0.0  # an untrained model scores low: keep detections to check their format
    img = torch.rand(3, 90, 120)
    with torch.no_grad():
        (out,) = model([img])
    n = len(out["boxes"])
    assert 0 < n <= model.config["detections_per_image"]
    assert out["boxes"].shape == (n, 4) and out["boxes"].dtype == torch.float32
    assert out["labels"].dtype == torch.int64 and set(out["labels"].tolist()) <= {1, 2}
    assert torch.all(out["scores"][:-1] >= out["scores"][1:]) and out["scores"].max() <= 1
    assert out["masks"].shape == (n, 1, 90, 120) and 0 <= out["masks"].min() and out["masks"].max() <= 1
    b = out["boxes"]
    assert torch.all(b[:, 2] >= b[:, 0]) and torch.all(b[:, 3] >= b[:, 1]) and b[:, 2].max() <= 120


def test_save_load_round_trip_gives_identical_outputs(tmp_path):
    xs, ys = as_inputs([rect_scene(np.random.default_rng(2), 96, 128)])
    model = _model()
    opt = torch.optim.SGD(model.parameters(), lr=0.01)
    for _ in range(2):  # move the weights and BatchNorm statistics off their initial values
        loss = sum(model.train()(xs, ys).values())
        opt.zero_grad()
        loss.backward()
        opt.step()
    save_model(model.eval(), tmp_path, (3, 96, 128))
    info = json.loads((tmp_path / "model.json").read_text())
    assert info["name"] == "mask_rcnn" and info["kwargs"] == model.config and info["output"] == "instances"
    loaded = load_model(tmp_path)
    assert isinstance(loaded, MaskRCNNSegmenter) and not loaded.training
    for m in (model, loaded):
        m.roi_heads.score_thresh = 0.0
    with torch.no_grad():
        a, b = model(xs)[0], loaded(xs)[0]
    assert len(a["boxes"]) > 0 and all(torch.equal(a[k], b[k]) for k in ("boxes", "labels", "scores", "masks"))


def test_registry_builds_and_names_it():
    model = build_model("mask_rcnn", num_classes=2, **SMALL)
    assert model_name(model) == "mask_rcnn" and model_name(build_mask_rcnn(2, **SMALL)) == "mask_rcnn"
    assert model.config["num_classes"] == 2 and model.config["backbone"] == "tiny"
    assert json.loads(json.dumps(model.config)) == model.config


def test_backbones_train_from_scratch_without_downloading(monkeypatch):
    def no_download(*_a, **_k):
        raise AssertionError("a builder tried to download weights")

    monkeypatch.setattr(torch.hub, "load_state_dict_from_url", no_download)
    monkeypatch.setattr(torch.hub, "download_url_to_file", no_download)
    tiny = build_mask_rcnn(3)
    r18 = build_mask_rcnn(3, "resnet18", fpn_channels=32)
    assert 1.0e6 < sum(p.numel() for p in tiny.parameters()) < 2.5e6
    assert sum(p.numel() for p in r18.backbone.body.parameters()) == 11_176_512  # ResNet-18 without avgpool/fc
    frozen = [n for m in (tiny, r18) for n, p in m.named_parameters() if not p.requires_grad]
    assert not frozen  # every layer trains (there are no pre-trained layers to keep)
    assert not any("Frozen" in type(m).__name__ for m in r18.modules())  # real BatchNorm, not frozen statistics


@pytest.mark.parametrize("kwargs, error", [
    ({"backbone": "resnet101"}, UnknownNameError),
    ({"anchor_sizes": [[16], [32], [64], [128]]}, ValueError),
    ({"anchor_sizes": [[16, 24], [32], [64], [128], [256]]}, ValueError),
    ({"widths": [8, 16, 32]}, ValueError),
    ({"num_classes": 1}, ValueError),
])
def test_bad_settings_are_refused(kwargs, error):
    with pytest.raises(error):
        build_model("mask_rcnn", **kwargs)


def test_overfits_a_few_rectangles():
    # 2 images of 1–3 rectangles, 60 steps at 128×128: the box AP50 on the training images reaches 1.0
    torch.set_flush_denormal(True)
    scenes = [rect_scene(np.random.default_rng(s), 128, 128) for s in (0, 1)]
    xs, ys = as_inputs(scenes)
    torch.manual_seed(0)
    model = build_mask_rcnn(3, min_size=128, max_size=128, widths=[16, 16, 32, 32], fpn_channels=32,
                            box_head_dim=128, mask_head_channels=[32, 32], rois_per_image=128)
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3, weight_decay=1e-4)
    try:
        for step in range(60):
            for g in opt.param_groups:
                g["lr"] = 2e-3 * min(1.0, 0.1 + step / 20)
            loss = sum(model.train()(xs, ys).values())
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
            opt.step()
    finally:
        torch.set_flush_denormal(False)
    predictions = [predict_instances(model, im, score_threshold=0.0) for im, _ in scenes]
    ap = coco_ap([t for _, t in scenes], predictions, n_classes=2)
    assert ap["bbox_ap50"] >= 0.5 and ap["segm_ap50"] >= 0.5, ap
    best = predict_instances(model, scenes[0][0], score_threshold=0.5)
    assert best and all(p.mask.shape == (128, 128) and p.mask.dtype == bool for p in best)


def test_a_run_time_threshold_gives_the_kept_instances_of_the_full_prediction():
    # predict_instances raises the detector's own box threshold to the caller's, which skips the mask
    # head on the boxes it would drop afterwards: the instances kept are exactly the same
    torch.manual_seed(1)
    model = build_mask_rcnn(3, min_size=128, max_size=128, widths=[8, 8, 16, 16], fpn_channels=16,
                            box_head_dim=32, mask_head_channels=[16])
    rgb = rect_scene(np.random.default_rng(2), 128, 128)[0]
    everything = predict_instances(model, rgb, score_threshold=0.0)
    assert len(everything) > 4
    threshold = float(np.median([p.score for p in everything]))
    kept = [p for p in everything if p.score >= threshold]
    got = predict_instances(model, rgb, score_threshold=threshold)
    assert model.roi_heads.score_thresh == 0.05  # restored
    assert len(got) == len(kept)
    for a, b in zip(got, kept):
        assert a.score == pytest.approx(b.score) and a.class_id == b.class_id
        np.testing.assert_allclose(a.box, b.box, atol=1e-4)
        np.testing.assert_array_equal(a.mask, b.mask)
