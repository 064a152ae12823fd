"""Polygon annotations (COCO, LabelMe) rasterised to instance maps."""

import json
from pathlib import Path

import cv2
import numpy as np
import pycocotools.mask as mask_util
import pytest

from binpick.errors import DatasetError, UnknownNameError
from binpick.synth.annotations import (
    PolygonInstance,
    rasterize,
    read_coco,
    read_labelme,
)

H, W = 80, 120
SQUARE = np.array([[10, 10], [40, 10], [40, 40], [10, 40]], np.float64)
OCTAGON = np.array([[80 + 20 * np.cos(a), 45 + 20 * np.sin(a)] for a in np.arange(8) * np.pi / 4 + np.pi / 8])
CLASSES = {"cube": 1, "prism": 2}


def _coco(tmp_path: Path, segs: list[object] | None = None) -> Path:
    segs = segs or [[SQUARE.ravel().tolist()], [OCTAGON.ravel().tolist()]]
    d = {
        "images": [{"id": 3, "file_name": "bin_000.png", "width": W, "height": H},
                   {"id": 4, "file_name": "empty.png", "width": W, "height": H}],
        "annotations": [{"id": 10 + i, "image_id": 3, "category_id": 5 + i, "segmentation": s, "iscrowd": 0}
                        for i, s in enumerate(segs)],
        "categories": [{"id": 5, "name": "cube"}, {"id": 6, "name": "prism"}],
    }
    p = tmp_path / "coco.json"
    p.write_text(json.dumps(d))
    return p


def _labelme(tmp_path: Path, extra: list[dict] | None = None) -> Path:
    shapes = [{"label": "cube", "points": SQUARE.tolist(), "shape_type": "polygon", "group_id": None},
              {"label": "prism", "points": OCTAGON.tolist(), "shape_type": "polygon", "group_id": None}]
    p = tmp_path / "bin_000.json"
    p.write_text(json.dumps({"imagePath": "bin_000.png", "imageHeight": H, "imageWidth": W,
                             "shapes": shapes + (extra or [])}))
    return p


def _direct() -> np.ndarray:
    m = np.zeros((H, W), np.int32)
    cv2.fillPoly(m, [np.round(SQUARE).astype(np.int32)], 1)
    cv2.fillPoly(m, [np.round(OCTAGON).astype(np.int32)], 2)
    return m


def test_coco_and_labelme_give_the_same_mask(tmp_path: Path) -> None:
    coco = read_coco(_coco(tmp_path))
    assert set(coco) == {"bin_000.png", "empty.png"} and coco["empty.png"] == []
    name, lm = read_labelme(_labelme(tmp_path))
    assert name == "bin_000.png"
    assert [i.class_name for i in coco["bin_000.png"]] == [i.class_name for i in lm] == ["cube", "prism"]
    m1, c1 = rasterize(coco["bin_000.png"], (H, W), CLASSES)
    m2, c2 = rasterize(lm, (H, W), CLASSES)
    assert m1.dtype == np.int32 and m1.shape == (H, W)
    assert np.array_equal(m1, m2) and c1 == c2 == {1: 1, 2: 2}
    assert np.array_equal(m1, _direct())
    assert (m1 == 1).sum() == 31 * 31  # fillPoly includes the boundary pixels


def test_coco_rle_round_trip(tmp_path: Path) -> None:
    direct = _direct()
    rles = []
    for i in (1, 2):
        rle = mask_util.encode(np.asfortranarray((direct == i).astype(np.uint8)))
        rles.append({"size": [int(v) for v in rle["size"]], "counts": rle["counts"].decode("ascii")})
    insts = read_coco(_coco(tmp_path, rles))["bin_000.png"]
    assert np.array_equal(rasterize(insts, (H, W), CLASSES)[0], direct)


def test_later_instances_draw_over_earlier() -> None:
    big = PolygonInstance("cube", (SQUARE,))
    small = PolygonInstance("prism", (SQUARE * 0.5 + 10,))
    m, c = rasterize([big, small], (H, W), CLASSES)
    assert m[17, 17] == 2 and m[35, 35] == 1 and c == {1: 1, 2: 2}
    with pytest.raises(UnknownNameError, match="cube, prism"):
        rasterize([PolygonInstance("screw", (SQUARE,))], (H, W), CLASSES)


def test_labelme_rectangle_groups_and_skipped_shapes(tmp_path: Path) -> None:
    extra = [{"label": "cube", "points": [[60, 60], [70, 70]], "shape_type": "rectangle", "group_id": 1},
             {"label": "cube", "points": [[90, 70], [100, 70], [100, 75]], "shape_type": "polygon", "group_id": 1},
             {"label": "cube", "points": [[5, 5], [8, 8]], "shape_type": "circle", "group_id": None}]
    with pytest.warns(UserWarning, match="skipped 1 shapes"):
        _, insts = read_labelme(_labelme(tmp_path, extra))
    assert len(insts) == 3 and len(insts[2].polygons) == 2
    m, _ = rasterize(insts, (H, W), CLASSES)
    assert np.all(m[60:71, 60:71] == 3) and m[72, 99] == 3


def test_malformed_files_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "broken_coco.json"
    bad.write_text("{not json")
    with pytest.raises(DatasetError, match=r"broken_coco\.json"):
        read_coco(bad)
    bad.write_text(json.dumps({"images": [], "categories": []}))
    with pytest.raises(DatasetError, match=r"broken_coco\.json.*'annotations'"):
        read_coco(bad)
    p = _coco(tmp_path, [[[1, 2, 3, 4]]])  # a polygon of two points
    with pytest.raises(DatasetError, match=r"coco\.json: annotation 10"):
        read_coco(p)
    lm = tmp_path / "broken_labelme.json"
    lm.write_text(json.dumps({"imagePath": "x.png", "shapes": [{"label": "cube"}]}))
    with pytest.raises(DatasetError, match=r"broken_labelme\.json.*'points'"):
        read_labelme(lm)
    with pytest.raises(DatasetError, match=r"missing\.json"):
        read_labelme(tmp_path / "missing.json")


def test_regions_to_ignore_get_an_id_but_no_class() -> None:
    crowd = PolygonInstance("cube", (SQUARE * 0.5 + 60,), iscrowd=True)
    marked = PolygonInstance("__ignore__", (SQUARE * 0.5 + 5,))  # LabelMe's convention, not a class name
    m, c = rasterize([PolygonInstance("prism", (SQUARE,)), crowd, marked], (H, W), CLASSES)
    assert c == {1: 2} and {1, 2, 3} <= set(np.unique(m).tolist())
