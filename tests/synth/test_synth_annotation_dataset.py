"""A user's COCO / LabelMe polygons become the same dataset the cell's captures are."""

import json

import cv2
import numpy as np
import pytest

from binpick.errors import DatasetError
from binpick.synth.annotation_dataset import import_annotations
from binpick.synth.border_labels import surface_border_mask
from binpick.training.data import read_index

SQUARE = [[10, 10], [40, 10], [40, 40], [10, 40]]
OCTAGON = [[70, 20], [85, 20], [95, 30], [95, 45], [85, 55], [70, 55], [60, 45], [60, 30]]


def _images(folder, names):
    folder.mkdir()
    for n in names:
        cv2.imwrite(str(folder / n), np.full((64, 112, 3), 90, np.uint8))


def _coco(path, names):
    images = [{"id": i + 1, "file_name": n, "width": 112, "height": 64} for i, n in enumerate(names)]
    anns = []
    for i in range(len(names)):
        anns.append({"id": 2 * i + 1, "image_id": i + 1, "category_id": 1, "iscrowd": 0,
                     "segmentation": [sum(SQUARE, [])]})
        anns.append({"id": 2 * i + 2, "image_id": i + 1, "category_id": 2, "iscrowd": 0,
                     "segmentation": [sum(OCTAGON, [])]})
    cats = [{"id": 1, "name": "cuboid"}, {"id": 2, "name": "octagonal_prism"}]
    path.write_text(json.dumps({"images": images, "annotations": anns, "categories": cats}))


def test_coco_and_labelme_import_to_the_same_masks(tmp_path):
    names = ["a.png", "b.png"]
    _images(tmp_path / "img", names)
    _coco(tmp_path / "coco.json", names)
    lm = tmp_path / "labelme"
    lm.mkdir()
    for n in names:
        shapes = [{"label": "cuboid", "points": SQUARE, "shape_type": "polygon"},
                  {"label": "octagonal_prism", "points": OCTAGON, "shape_type": "polygon"}]
        (lm / f"{n}.json").write_text(json.dumps({"imagePath": n, "shapes": shapes}))
    classes = ("cuboid", "octagonal_prism")
    a = import_annotations(tmp_path / "img", tmp_path / "coco.json", tmp_path / "A", classes, border_px=2)
    b = import_annotations(tmp_path / "img", lm, tmp_path / "B", classes, border_px=2)
    assert a["n_samples"] == b["n_samples"] == 2
    index = read_index(tmp_path / "A")
    assert index.n_classes == 5
    ids = np.zeros((64, 112), np.int32)
    cv2.fillPoly(ids, [np.array(SQUARE)], 1)
    cv2.fillPoly(ids, [np.array(OCTAGON)], 2)
    expected = surface_border_mask(ids, {1: 1, 2: 2}, 2, 2)
    for label in index.labels:
        ma = cv2.imread(str(tmp_path / "A" / label["mask"]), cv2.IMREAD_UNCHANGED)
        mb = cv2.imread(str(tmp_path / "B" / label["mask"]), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(ma, mb)
        np.testing.assert_array_equal(ma, expected)


def test_unreadable_images_are_skipped_and_counted(tmp_path):
    _images(tmp_path / "img", ["a.png", "b.png", "c.png"])
    (tmp_path / "img" / "c.png").write_bytes(b"not a png")
    _coco(tmp_path / "coco.json", ["a.png", "b.png", "c.png"])
    m = import_annotations(tmp_path / "img", tmp_path / "coco.json", tmp_path / "out", ("cuboid", "octagonal_prism"))
    assert m["n_samples"] == 2 and m["skipped"] == {"c.png": "missing or unreadable image"}
    with pytest.raises(DatasetError, match="not found"):
        import_annotations(tmp_path / "img", tmp_path / "nope.json", tmp_path / "x", ("cuboid",))
