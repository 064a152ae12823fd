"""COCO box and mask AP of instance predictions, ground truth from instance-id images."""

import numpy as np
import pytest
import torch
from torch import nn

from binpick.errors import ImageError
from binpick.perception.mask_ap import AP_KEYS, Instance, coco_ap, instances_from_ids, predict_instances


def _ids(h=64, w=80, rects=((1, 5, 5, 20, 15), (2, 40, 30, 25, 20), (3, 10, 40, 12, 12))):
    ids = np.zeros((h, w), np.uint16)
    for k, x, y, rw, rh in rects:
        ids[y:y + rh, x:x + rw] = k
    return ids


def _perfect(t):
    return [Instance(m, b, 0.9, int(c)) for m, b, c in zip(t.masks, t.boxes, t.labels)]


def _shifted(inst, dx):
    return Instance(np.roll(inst.mask, dx, axis=1), inst.box + np.float32([dx, 0, dx, 0]), inst.score, inst.class_id)


def test_instances_from_ids():
    ids = _ids()
    ids[0, 0] = 9  # a one-pixel sliver of part 9
    t = instances_from_ids(ids, {1: 1, 2: 2, 3: 1, 9: 2}, min_pixels=16)
    assert len(t) == 3 and t.labels.tolist() == [1, 2, 1] and t.labels.dtype == np.int64
    np.testing.assert_array_equal(t.boxes[0], [5, 5, 25, 20])  # pixel edges: columns 5..24 → x2 = 25
    assert t.masks.shape == (3, 64, 80) and t.masks.dtype == bool and t.masks[1].sum() == 25 * 20
    assert len(instances_from_ids(ids, {1: 1})) == 1  # ids without a class are not instances
    empty = instances_from_ids(np.zeros((8, 9), np.uint16), {})
    assert empty.masks.shape == (0, 8, 9) and empty.boxes.shape == (0, 4)
    with pytest.raises(ImageError):
        instances_from_ids(np.zeros((4, 4), np.float32), {})


def test_perfect_predictions_score_one_and_a_shifted_one_less():
    gts = [instances_from_ids(_ids(), {1: 1, 2: 2, 3: 1}),
           instances_from_ids(_ids(rects=((1, 10, 20, 30, 30),)), {1: 2})]
    perfect = [_perfect(t) for t in gts]
    ap = coco_ap(gts, perfect, n_classes=2)
    assert set(ap) == set(AP_KEYS) and all(v == pytest.approx(1.0) for v in ap.values()), ap
    shifted = [list(p) for p in perfect]
    shifted[1][0] = _shifted(shifted[1][0], 6)  # IoU with its ground truth ≈ 0.67
    ap = coco_ap(gts, shifted, n_classes=2)
    assert ap["bbox_ap50"] == pytest.approx(1.0) and ap["segm_ap50"] == pytest.approx(1.0)
    assert ap["bbox_ap"] < 1.0 and ap["segm_ap"] < 1.0 and ap["bbox_ap75"] < 1.0
    wrong_class = [list(p) for p in perfect]
    wrong_class[1][0] = wrong_class[1][0]._replace(class_id=1)
    assert coco_ap(gts, wrong_class, n_classes=2)["segm_ap50"] < 1.0


def test_masks_and_boxes_are_scored_separately():
    gt = [instances_from_ids(_ids(rects=((1, 10, 10, 30, 30),)), {1: 1})]
    (p,) = _perfect(gt[0])
    hollow = p.mask.copy()
    hollow[15:35, 15:35] = False  # right box, mask IoU 500/900
    ap = coco_ap(gt, [[p._replace(mask=hollow)]])
    assert ap["bbox_ap"] == pytest.approx(1.0) and ap["segm_ap50"] == pytest.approx(1.0) and ap["segm_ap75"] == 0


def test_no_predictions_give_zero_and_mismatched_lists_are_refused():
    gts = [instances_from_ids(_ids(), {1: 1, 2: 2, 3: 1})]
    assert all(v == 0.0 for v in coco_ap(gts, [[]], n_classes=2).values())
    with pytest.raises(ValueError):
        coco_ap(gts, [[], []])


class _FixedDetector(nn.Module):
    """Returns the same detections for every image, as torchvision's detectors format them."""

    def forward(self, images):
        h, w = images[0].shape[1:]
        masks = torch.zeros(3, 1, h, w)
        masks[0, 0, 2:10, 3:12] = 0.9
        masks[1, 0, 20:30, 20:40] = 0.6
        masks[2, 0, :5, :5] = 0.4
        return [{"boxes": torch.tensor([[3.0, 2, 12, 10], [20, 20, 40, 30], [0, 0, 5, 5]]),
                 "labels": torch.tensor([1, 2, 1]), "scores": torch.tensor([0.95, 0.6, 0.2]), "masks": masks}
                for _ in images]


def test_predict_instances_thresholds_and_restores_the_mode():
    model = _FixedDetector().train()
    rgb = np.zeros((40, 50, 3), np.uint8)
    got = predict_instances(model, rgb, score_threshold=0.5, mask_threshold=0.5)
    assert model.training
    assert [p.class_id for p in got] == [1, 2] and got[0].score == pytest.approx(0.95)
    assert got[0].mask.shape == (40, 50) and got[0].mask.dtype == bool and got[0].mask.sum() == 8 * 9
    np.testing.assert_array_equal(got[1].box, [20, 20, 40, 30])
    assert len(predict_instances(model, rgb, score_threshold=0.0)) == 3
    assert predict_instances(model, rgb, mask_threshold=0.7)[1].mask.sum() == 0
    with pytest.raises(ImageError):
        predict_instances(model, np.zeros((40, 50), np.uint8))


def test_the_accumulator_is_coco_ap_one_image_at_a_time():
    from binpick.perception.mask_ap import MaskApAccumulator

    t1 = instances_from_ids(_ids(), {1: 1, 2: 2, 3: 1})
    t2 = instances_from_ids(_ids(90, 120), {1: 2, 2: 2, 3: 1})
    preds = [_perfect(t1)[:2], [_shifted(p, 3) for p in _perfect(t2)]]
    acc = MaskApAccumulator()
    for t, p in zip((t1, t2), preds):
        acc.add(t, p)
    assert len(acc) == 2 and acc.result(2) == coco_ap([t1, t2], preds, 2)
