"""Detection boxes: IoU, greedy NMS and precision/recall matching, on hand-made cases."""

import numpy as np
import pytest

from binpick.perception.boxes import Detections, box_iou, evaluate_detections, non_max_suppression


def test_nms_hand_case():
    boxes = np.array([[0, 0, 10, 10], [1, 0, 10, 10], [20, 20, 10, 10], [0, 5, 10, 10], [21, 21, 10, 10]], float)
    scores = np.array([0.9, 0.8, 0.5, 0.7, 0.95])
    # IoU(0,1) = 90/110 = 0.82; IoU(0,3) = 50/150 = 0.33; IoU(2,4) = 81/119 = 0.68
    assert box_iou(boxes[0], boxes[1])[0, 0] == pytest.approx(90 / 110)
    assert non_max_suppression(boxes, scores, 0.5).tolist() == [4, 0, 3]
    assert non_max_suppression(boxes, scores, 0.3).tolist() == [4, 0]
    assert non_max_suppression(boxes, scores, 0.9).tolist() == [4, 0, 1, 3, 2]
    assert non_max_suppression(np.zeros((0, 4)), np.zeros(0), 0.5).tolist() == []


def test_evaluation_hand_case():
    gt = [np.array([[0, 0, 10, 10], [50, 50, 10, 10]], float), np.zeros((0, 4))]
    preds = [Detections(np.array([[1, 1, 10, 10], [0, 0, 10, 10], [80, 80, 5, 5]], float), np.array([0.5, 0.9, 0.1])),
             Detections(np.array([[0, 0, 4, 4]], float), np.array([0.3]))]
    m = evaluate_detections(preds, gt)
    # [0,0] matches the first truth; [1,1] (IoU 0.68) finds it taken; one truth is missed
    assert (m.true_positives, m.false_positives, m.false_negatives) == (1, 3, 1)
    assert m.precision == pytest.approx(0.25) and m.recall == pytest.approx(0.5)
