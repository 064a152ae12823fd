"""Scoring a U-Net's class maps on a labelled bin folder of any image sizes; mixed sizes at training."""

import json

import cv2
import numpy as np
import pytest

from binpick.synth.border_labels import surface_border_mask
from binpick.training.data import load_class_maps, read_index
from binpick.training.mixed_size_proxy import MixedSizeConfig, write_mixed_size_proxy
from binpick.training.segmentation_evaluation import SegmentationEvalConfig, model_resize_mode, score_dataset

SHADE = 40  # the test images' red channel is SHADE × the true label, so an 'oracle' can read it back


def _scene(w, h, seed):
    """Instance ids of 3 to 4 touching rectangles of classes 1 and 2, plus one 4-pixel sliver."""
    rng = np.random.default_rng(seed)
    ids = np.zeros((h, w), np.int32)
    classes = {}
    n = 3 + seed % 2
    for k in range(1, n + 1):
        x0 = int((k - 1) * w / n)
        y0 = int(rng.integers(0, h // 4))
        ids[y0:y0 + h // 2, x0:x0 + int(w / n)] = k
        classes[k] = 1 + k % 2
    ids[h - 2:h, w - 2:w] = 9  # a sliver, to be ignored
    classes[9] = 1
    return ids, classes


def _folder(root, sizes):
    """A ``binpick bins import``-like folder: images whose red channel encodes the label mask."""
    lines = []
    for i, (w, h) in enumerate(sizes):
        ids, classes = _scene(w, h, i)
        mask = surface_border_mask(ids, classes, 2, max(1, w // 40))
        rgb = np.zeros((h, w, 3), np.uint8)
        rgb[..., 0] = mask * SHADE
        for sub, img in (("images", rgb[..., ::-1]), ("masks", mask), ("instances", ids.astype(np.uint16))):
            (root / sub).mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(root / sub / f"{i:06d}.png"), img)
        lines.append(json.dumps({"file": f"images/{i:06d}.png", "mask": f"masks/{i:06d}.png",
                                 "instances": f"instances/{i:06d}.png",
                                 "instance_class": {str(k): v for k, v in classes.items()}}))
    (root / "labels.jsonl").write_text("\n".join(lines) + "\n")
    (root / "manifest.json").write_text(json.dumps({
        "complete": True, "fingerprint": "test", "n_object_classes": 2, "border_px": 4,
        "classes": {"1": "cube surface", "2": "prism surface", "3": "cube border", "4": "prism border"},
        "classes_by_part": {"cube": 1, "prism": 2}}))
    return root


def _oracle(swap=False):
    def predict(rgb):
        label = (rgb[..., 0] // SHADE).astype(int)
        if swap:  # the right parts, the wrong kinds
            label = np.array([0, 2, 1, 4, 3])[label]
        return np.eye(5, dtype=np.float32)[label]

    return predict


SIZES = [(200, 120), (600, 360), (320, 240)]


def test_a_perfect_prediction_scores_one_at_every_size(tmp_path):
    index = read_index(_folder(tmp_path, SIZES), min_samples=1)
    r = score_dataset(index, _oracle(), SegmentationEvalConfig(min_gt_area_px=10))
    assert r["images_scored"] == 3 and r["images_skipped"] == {}
    assert r["image_sizes"] == {"min_wh": [200, 120], "max_wh": [600, 360]}
    assert r["foreground_iou"] == 1.0 and r["mean_iou"] == 1.0
    assert set(r["iou_per_object_class"]) == {"cube", "prism"} and r["iou_per_class"]["prism border"] == 1.0
    assert r["instance_f1"] == r["instance_f1_agnostic"] == 1.0
    assert r["instances"] == {"tp": 10, "fp": 0, "fn": 0, "f1": 1.0}  # 3 + 4 + 3 parts; the slivers ignored
    assert r["n_true_instances"] == 10 and r["mask_ap"]["segm_ap50"] == pytest.approx(1.0)
    assert [row["size_wh"] for row in r["images"]] == [list(s) for s in SIZES]


def test_the_wrong_kind_counts_only_where_the_class_matters(tmp_path):
    index = read_index(_folder(tmp_path, SIZES), min_samples=1)
    r = score_dataset(index, _oracle(swap=True), SegmentationEvalConfig(min_gt_area_px=10))
    assert r["instance_f1_agnostic"] == 1.0 and r["instances_agnostic"]["fp"] == 0
    assert r["instance_f1"] == 0.0 and r["instances"] == {"tp": 0, "fp": 10, "fn": 10, "f1": 0.0}
    assert r["iou_per_object_class"] == {"cube": 0.0, "prism": 0.0} and r["foreground_iou"] == 1.0
    assert r["mask_ap_agnostic"]["segm_ap50"] == pytest.approx(1.0) and r["mask_ap"]["segm_ap50"] == 0.0


def test_slivers_are_ignored_by_size_or_by_share_and_damaged_images_skipped(tmp_path):
    root = _folder(tmp_path, SIZES)
    cv2.imwrite(str(root / "masks" / "000001.png"), np.zeros((10, 10), np.uint8))  # labels of another size
    index = read_index(root, min_samples=1)
    counted = score_dataset(index, _oracle(), SegmentationEvalConfig(min_gt_area_px=0, mask_ap=False))
    assert counted["images_skipped"] == {"images/000001.png": "labels are 10x10 px, the image 600x360 px"}
    assert counted["n_true_instances"] == (3 + 1) + (3 + 1)  # the 2×2 slivers count
    share = score_dataset(index, _oracle(), SegmentationEvalConfig(min_gt_area_px=0, min_gt_area_ratio=0.05))
    assert share["n_true_instances"] == 6 and share["mask_ap"] is not None


def test_training_letterboxes_a_dataset_of_mixed_sizes_and_stretches_one_of_one_size(tmp_path):
    mixed = read_index(_folder(tmp_path / "mixed", SIZES))
    images, masks, mode = load_class_maps(mixed, (64, 48))
    assert mode == "letterbox" and images.shape == (3, 48, 64, 3) and masks.shape == (3, 48, 64)
    assert not masks[0, :5].any() and not images[0, :5].any()  # 200×120 in 64×48: 9 padding rows
    one = read_index(_folder(tmp_path / "one", SIZES[:1] * 2))
    assert load_class_maps(one, (64, 48))[2] == "stretch"
    assert model_resize_mode(tmp_path / "no-model") == "stretch"


def test_the_mixed_size_proxy_spreads_the_parts_size(tmp_path):
    src = _folder(tmp_path / "src", [(288, 224)] * 3)
    cfg = MixedSizeConfig(copies=4, scale=(1.1, 3.3), min_wh=(320, 176), max_wh=(939, 704), seed=3)
    m = write_mixed_size_proxy(src, tmp_path / "out", cfg)
    index = read_index(tmp_path / "out")
    assert m["n_samples"] == 12 and m["mixed_size"]["copies"] == 4
    scales = [lb["scale"] for lb in index.labels]
    assert min(scales) >= 1.1 - 1e-6 and max(scales) <= 3.3 + 1e-6 and max(scales) / min(scales) > 1.5
    sizes = set()
    for lb in index.labels:
        img = cv2.imread(str(index.root / lb["file"]))
        mask = cv2.imread(str(index.root / lb["mask"]), cv2.IMREAD_UNCHANGED)
        ids = cv2.imread(str(index.root / lb["instances"]), cv2.IMREAD_UNCHANGED)
        h, w = img.shape[:2]
        assert mask.shape == ids.shape == (h, w) and 320 <= w <= 939 and 176 <= h <= 704
        classed = np.isin(ids, [int(k) for k in lb["instance_class"]])
        assert np.array_equal(mask > 0, classed)
        sizes.add((w, h))
    assert len(sizes) > 6
