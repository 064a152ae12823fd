"""A bin-capture folder: read as images and instance targets, and a model's COCO AP on it."""

import json

import cv2
import numpy as np
import pytest
import torch

from binpick.errors import DatasetError
from binpick.perception.mask_ap import AP_KEYS
from binpick.training.instance_captures import load_instance_captures
from binpick.training.mask_ap_evaluation import evaluate_mask_ap


def _ids(h=64, w=80, rects=((1, 5, 5, 20, 15), (2, 40, 30, 25, 20), (3, 10, 40, 12, 12))):
    ids = np.zeros((h, w), np.uint16)
    for k, x, y, rw, rh in rects:
        ids[y:y + rh, x:x + rw] = k
    return ids


def write_captures(root, scenes):
    """A minimal ``binpick bins capture`` folder: images/, instances/, labels.jsonl, manifest.json."""
    lines = []
    for i, (rgb, ids, classes) in enumerate(scenes):
        (root / "images").mkdir(parents=True, exist_ok=True)
        (root / "instances").mkdir(exist_ok=True)
        cv2.imwrite(str(root / "images" / f"{i:06d}.png"), rgb[..., ::-1])
        cv2.imwrite(str(root / "instances" / f"{i:06d}.png"), ids.astype(np.uint16))
        lines.append(json.dumps({"file": f"images/{i:06d}.png", "instances": f"instances/{i:06d}.png",
                                 "instance_class": {str(k): v for k, v in classes.items()}}))
    (root / "labels.jsonl").write_text("\n".join(lines) + "\n")
    (root / "manifest.json").write_text(json.dumps({"complete": True, "fingerprint": "test", "n_object_classes": 2,
                                                    "classes_by_part": {"cuboid": 1, "octagonal_prism": 2}}))
    return root


def test_load_instance_captures_resizes_images_and_ids(tmp_path):
    ids = _ids(128, 160)
    rgb = np.zeros((128, 160, 3), np.uint8)
    rgb[ids > 0] = 200
    write_captures(tmp_path, [(rgb, ids, {1: 1, 2: 2, 3: 1}), (rgb, ids, {1: 2, 2: 2})])
    images, targets, manifest = load_instance_captures(tmp_path, (80, 64), min_pixels=16)
    assert images.shape == (2, 64, 80, 3) and manifest["n_object_classes"] == 2
    assert [t.labels.tolist() for t in targets] == [[1, 2, 1], [2, 2]]
    np.testing.assert_array_equal(targets[0].boxes[0], [3, 3, 13, 10])  # nearest: pixel x reads source 2x
    assert targets[0].masks.shape == (3, 64, 80)
    assert len(load_instance_captures(tmp_path, (80, 64), min_pixels=50)[1][0]) == 2  # part 3: 36 px at half size


def test_load_instance_captures_needs_instance_images(tmp_path):
    write_captures(tmp_path, [(np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8)), {})] * 2)
    (tmp_path / "labels.jsonl").write_text("\n".join(json.dumps({"file": f"images/{i:06d}.png"}) for i in range(2)))
    with pytest.raises(DatasetError, match="instance images"):
        load_instance_captures(tmp_path, (8, 8))


def test_evaluate_mask_ap_runs_a_model_on_a_capture_folder(tmp_path):
    from binpick.models import build_mask_rcnn

    ids = _ids(64, 80)
    rgb = np.full((64, 80, 3), 50, np.uint8)
    rgb[ids > 0] = 200
    write_captures(tmp_path, [(rgb, ids, {1: 1, 2: 2, 3: 1})] * 2)
    torch.manual_seed(0)
    model = build_mask_rcnn(3, min_size=64, max_size=80, widths=[4, 4, 8, 8], fpn_channels=8, box_head_dim=16,
                            mask_head_channels=[8])
    out = evaluate_mask_ap(model, tmp_path)
    assert out["n_images"] == 2 and out["n_instances"] == 6 and out["size"] == [80, 64]
    assert out["instances_ms_2threads"] > 0
    assert all(0.0 <= out[k] <= 1.0 for k in AP_KEYS)
