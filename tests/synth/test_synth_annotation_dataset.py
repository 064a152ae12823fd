"""A user's COCO / LabelMe polygons become the same dataset the cell's captures are."""

import json

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, DatasetError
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


def test_photos_of_mixed_sizes_keep_their_sizes_and_a_border_relative_to_each(tmp_path):
    sizes = [(112, 64), (336, 192)]  # the second is the first at 3x
    (tmp_path / "img").mkdir()
    lm = tmp_path / "labelme"
    lm.mkdir()
    for k, (w, h) in enumerate(sizes):
        s = w // 112
        cv2.imwrite(str(tmp_path / "img" / f"{k}.png"), np.full((h, w, 3), 90, np.uint8))
        shapes = [{"label": "cuboid", "points": (np.array(SQUARE) * s).tolist()},
                  {"label": "__ignore__", "points": (np.array(OCTAGON) * s).tolist()}]
        (lm / f"{k}.json").write_text(json.dumps({"imagePath": f"{k}.png", "shapes": shapes}))
    m = import_annotations(tmp_path / "img", lm, tmp_path / "out", ("cuboid",), border_frac=1 / 56)
    assert m["image_sizes"] == {"min_wh": [112, 64], "max_wh": [336, 192]} and m["border_frac"] == 1 / 56
    index = read_index(tmp_path / "out")
    assert [lb["border_px"] for lb in index.labels] == [2, 6] and [lb["size"] for lb in index.labels] == [
        [112, 64], [336, 192]]
    small, big = (cv2.imread(str(tmp_path / "out" / lb["mask"]), cv2.IMREAD_UNCHANGED) for lb in index.labels)
    assert big.shape == (192, 336) and (big == 2).sum() == pytest.approx(9 * (small == 2).sum(), rel=0.1)
    assert index.labels[0]["instance_class"] == {"1": 1}  # the ignored region has an id, no class
    ids = cv2.imread(str(tmp_path / "out" / index.labels[0]["instances"]), cv2.IMREAD_UNCHANGED)
    assert set(np.unique(ids).tolist()) == {0, 1, 2} and not small[ids == 2].any()
    with pytest.raises(ConfigError):
        import_annotations(tmp_path / "img", lm, tmp_path / "x", ("cuboid",), border_frac=0.7)
