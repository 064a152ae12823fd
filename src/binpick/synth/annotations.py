"""Polygon annotations of real photos (paper 3.1–3.2): read COCO or LabelMe JSON, rasterise
to an instance id map with OpenCV, then :func:`binpick.synth.border_labels.surface_border_mask`
turns it into the surface / border class mask.

Pixel convention: polygon vertices are ``(x, y)`` = ``(u, v)`` pixels, rounded to the
nearest pixel centre and filled with ``cv2.fillPoly``, boundary pixels included (as the
paper's OpenCV mask generation does; pycocotools' own rasteriser covers about half a
pixel less on each side).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.errors import DatasetError, UnknownNameError

__all__ = ["IGNORE_LABELS", "PolygonInstance", "rasterize", "read_coco", "read_labelme"]

#: Labels that mark a region to ignore, not an object (LabelMe's convention).
IGNORE_LABELS = frozenset({"__ignore__"})


@dataclass(frozen=True, eq=False)
class PolygonInstance:
    """One annotated object.

    Attributes:
        class_name: the object class, e.g. ``"cube"``.
        polygons: one or more ``(N, 2)`` float64 ``(x, y)`` pixel outlines, ``N >= 3``;
            several polygons are the union of the object's visible pieces.
        iscrowd: COCO ``iscrowd`` flag (a region of many objects, usually ignored when
            scoring; see ``gt_ignore`` of :func:`binpick.perception.instance_f1.match_instances`).
    """

    class_name: str
    polygons: tuple[np.ndarray, ...]
    iscrowd: bool = False

    def __post_init__(self) -> None:
        polys = tuple(np.array(p, dtype=np.float64) for p in self.polygons)  # own read-only copies
        for p in polys:
            if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3 or not np.all(np.isfinite(p)):
                raise DatasetError(f"a polygon of {self.class_name!r} must be (N >= 3, 2) finite x, y; got {p.shape}")
            p.setflags(write=False)
        if not polys:
            raise DatasetError(f"instance of {self.class_name!r} has no polygon")
        object.__setattr__(self, "polygons", polys)


def _load_json(path: Path) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise DatasetError(f"cannot read annotation file {path}: {e}") from None


def _need(d: Any, key: str, path: Path, where: str) -> Any:
    if not isinstance(d, dict) or key not in d:
        raise DatasetError(f"{path}: {where} lacks key {key!r}; export the annotations again in that format")
    return d[key]


def _flat_polygon(flat: Any, path: Path, where: str) -> np.ndarray:
    a = np.asarray(flat, dtype=np.float64) if isinstance(flat, list) else np.zeros(0)
    if a.ndim != 1 or a.size < 6 or a.size % 2:
        raise DatasetError(f"{path}: {where} has a polygon that is not a flat [x1, y1, x2, y2, ...] list "
                           "of at least 3 points")
    return a.reshape(-1, 2)


def _rle_polygons(seg: dict[str, Any], path: Path, where: str) -> list[np.ndarray]:
    """Outer contours of an RLE mask (holes are filled: parts have none)."""
    import pycocotools.mask as mask_util

    try:
        h, w = (int(v) for v in seg["size"])
        counts = seg["counts"]
        rle = mask_util.frPyObjects(seg, h, w) if isinstance(counts, list) else \
            {"size": [h, w], "counts": counts.encode("ascii") if isinstance(counts, str) else counts}
        with warnings.catch_warnings():  # pycocotools' decode under numpy 2
            warnings.simplefilter("ignore", DeprecationWarning)
            mask = mask_util.decode(rle)
    except (KeyError, TypeError, ValueError) as e:
        raise DatasetError(f"{path}: {where} has an unreadable RLE segmentation ({e})") from None
    contours, _ = cv2.findContours(np.ascontiguousarray(mask), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    polys = [c.reshape(-1, 2).astype(np.float64) for c in contours]
    # Tiny 1- or 2-point pieces become a degenerate triangle (fillPoly still paints them).
    return [np.vstack([p, np.repeat(p[-1:], 3 - len(p), 0)]) if len(p) < 3 else p for p in polys]


_MALFORMED = (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError)


def _malformed(path: Path, fmt: str, e: Exception) -> DatasetError:
    return DatasetError(f"{path}: malformed {fmt} annotations ({type(e).__name__}: {str(e).splitlines()[0][:100] if str(e) else ''}); "
                        "export them again in that format")


def read_coco(path: Path) -> dict[str, list[PolygonInstance]]:
    """Instances per image of a COCO instance-segmentation JSON (:func:`_read_coco`); anything malformed is a
    DatasetError naming the file."""
    try:
        return _read_coco(Path(path))
    except _MALFORMED as e:
        raise _malformed(Path(path), "COCO", e) from None


def read_labelme(path: Path) -> tuple[str, list[PolygonInstance]]:
    """Instances of one LabelMe JSON file (:func:`_read_labelme`); anything malformed is a DatasetError
    naming the file."""
    try:
        return _read_labelme(Path(path))
    except _MALFORMED as e:
        raise _malformed(Path(path), "LabelMe", e) from None


def _read_coco(path: Path) -> dict[str, list[PolygonInstance]]:
    """Instances per image of a COCO instance-segmentation JSON.

    ``segmentation`` may be polygons (list of flat ``[x1, y1, ...]`` lists) or RLE
    (compressed, as :func:`binpick.synth.export_coco` writes, or uncompressed); RLE
    masks are turned into their outer contours, so ``rasterize`` reproduces them
    exactly up to holes. Annotations with an empty mask are skipped.

    Args:
        path: the JSON file.

    Returns:
        ``{image file_name: [PolygonInstance, ...]}`` in annotation order; every image
        is listed, also those without annotations.
    """
    path = Path(path)
    d = _load_json(path)
    images = _need(d, "images", path, "the file")
    anns = _need(d, "annotations", path, "the file")
    cats = _need(d, "categories", path, "the file")
    cat_name = {_need(c, "id", path, "a category"): str(_need(c, "name", path, "a category")) for c in cats}
    file_of: dict[Any, str] = {}
    for im in images:
        file_of[_need(im, "id", path, "an image")] = str(_need(im, "file_name", path, "an image"))
    if len(set(file_of.values())) != len(file_of):
        raise DatasetError(f"{path}: several images share a file_name; give each image its own file name")
    out: dict[str, list[PolygonInstance]] = {f: [] for f in file_of.values()}
    for a in anns:
        where = f"annotation {a.get('id', '?') if isinstance(a, dict) else '?'}"
        image_id, cat_id = _need(a, "image_id", path, where), _need(a, "category_id", path, where)
        seg = _need(a, "segmentation", path, where)
        if image_id not in file_of or cat_id not in cat_name:
            raise DatasetError(f"{path}: {where} refers to image {image_id} / category {cat_id}, "
                               "which the file does not list")
        if isinstance(seg, dict):
            polys = _rle_polygons(seg, path, where)
        elif isinstance(seg, list):
            polys = [_flat_polygon(p, path, where) for p in seg]
        else:
            raise DatasetError(f"{path}: {where} has a segmentation that is neither polygons nor RLE")
        if polys:
            out[file_of[image_id]].append(PolygonInstance(cat_name[cat_id], tuple(polys), bool(a.get("iscrowd", 0))))
    return out


def _read_labelme(path: Path) -> tuple[str, list[PolygonInstance]]:
    """Instances of one LabelMe JSON file.

    ``shape_type`` ``"polygon"`` (the default when missing) and ``"rectangle"`` (two
    opposite corners) are read; shapes with the same ``label`` and a non-null
    ``group_id`` form one instance. Other shape types (circle, line, point, ...) are
    skipped with a ``UserWarning`` that counts them.

    Args:
        path: the JSON file.

    Returns:
        ``(imagePath, [PolygonInstance, ...])`` in shape order.
    """
    path = Path(path)
    d = _load_json(path)
    image_path = str(_need(d, "imagePath", path, "the file"))
    groups: dict[tuple[str, Any], list[np.ndarray]] = {}
    skipped: dict[str, int] = {}
    for i, s in enumerate(_need(d, "shapes", path, "the file")):
        where = f"shape {i}"
        label, pts = str(_need(s, "label", path, where)), _need(s, "points", path, where)
        kind = s.get("shape_type") or "polygon"
        a = np.asarray(pts, dtype=np.float64) if isinstance(pts, list) else np.zeros(0)
        if kind == "rectangle":
            if a.shape != (2, 2):
                raise DatasetError(f"{path}: {where} is a rectangle without exactly 2 corner points")
            (x0, y0), (x1, y1) = a
            a = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        elif kind == "polygon":
            if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 3:
                raise DatasetError(f"{path}: {where} is a polygon without at least 3 [x, y] points")
        else:
            skipped[kind] = skipped.get(kind, 0) + 1
            continue
        gid = s.get("group_id")
        groups.setdefault((label, i if gid is None else ("group", gid)), []).append(a)
    if skipped:
        warnings.warn(f"{path}: skipped {sum(skipped.values())} shapes of unsupported types {skipped}; "
                      "only polygon and rectangle shapes are instances", stacklevel=2)
    return image_path, [PolygonInstance(label, tuple(polys)) for (label, _), polys in groups.items()]


def rasterize(
    instances: Sequence[PolygonInstance], size_hw: tuple[int, int], class_ids: Mapping[str, int]
) -> tuple[np.ndarray, dict[int, int]]:
    """Instance id map of polygon instances.

    Each polygon of an instance is filled (their union); later instances are drawn
    over earlier ones. Vertices are rounded to the nearest pixel; parts outside the
    image are clipped. Regions to ignore (COCO ``iscrowd``, LabelMe's ``__ignore__``
    label, :data:`IGNORE_LABELS`) get an id but no class: they are background to the
    masks and ignored when scoring, like clutter in the cell's captures.

    Args:
        instances: the instances, instance ``i`` gets id ``i + 1``.
        size_hw: ``(H, W)`` image size in pixels.
        class_ids: class name -> class id.

    Returns:
        ``(H, W)`` int32 ids (0 = none; an id may be absent if fully covered) and
        ``{instance id: class id}`` for every instance that is not a region to ignore.
    """
    h, w = (int(v) for v in size_hw)
    if h <= 0 or w <= 0:
        raise DatasetError(f"size_hw must be positive (H, W) pixels, got {tuple(size_hw)}")
    ids = np.zeros((h, w), np.int32)
    classes: dict[int, int] = {}
    for i, inst in enumerate(instances, start=1):
        ignored = inst.iscrowd or inst.class_name in IGNORE_LABELS
        if not ignored and inst.class_name not in class_ids:
            raise UnknownNameError("class name", inst.class_name, class_ids.keys())
        if not ignored:
            classes[i] = int(class_ids[inst.class_name])
        for p in inst.polygons:
            cv2.fillPoly(ids, [np.round(p).astype(np.int32)], i)
    return ids, classes
