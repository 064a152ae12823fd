"""COCO instance-segmentation export of a synthesised dataset (RLE masks, pycocotools).

One annotation per *visible* target-part instance (interferents are never
annotated). Needs the per-instance maps ``instances/NNNNNN.png`` (series 2, or
series 1 with ``write_instances=True``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.errors import DatasetError

__all__ = ["export_coco", "coco_dict"]


def _read_instances(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim != 2:
        raise DatasetError(f"instance map {path} is missing or unreadable: resume the synthesis run to rebuild it")
    return img


def coco_dict(dataset_dir: str | Path) -> dict[str, Any]:
    """The COCO ``{"info", "images", "annotations", "categories"}`` dict of ``dataset_dir``.

    ``image.id`` = sample index; ``annotation.id`` = running number from 1;
    ``segmentation`` = compressed RLE (``counts`` as str); ``bbox`` = ``[x, y, w, h]`` px.
    """
    import pycocotools.mask as mask_util

    root = Path(dataset_dir)
    try:
        manifest = json.loads((root / "manifest.json").read_text())
        lines = (root / "labels.jsonl").read_text().splitlines()
    except (OSError, ValueError) as e:
        raise DatasetError(f"{root} is not a finished synthesised dataset ({e}): run the synthesis first") from None
    if not manifest.get("complete"):
        raise DatasetError(f"{root} is an unfinished run: rerun the synthesis to resume it, then export")
    images, anns = [], []
    for line in lines:
        lab = json.loads(line)
        if "instances" not in lab:
            raise DatasetError(f"{root} has no instance maps (series 1 without write_instances): "
                               "synthesise again with write_instances=True to export COCO")
        inst = _read_instances(root / lab["instances"])
        W, H = lab["size"]
        images.append({"id": lab["index"], "file_name": lab["file"], "width": W, "height": H})
        for part in lab["parts"]:
            m = np.asfortranarray((inst == part["instance"]).astype(np.uint8))
            if not m.any():
                continue
            rle = mask_util.encode(m)
            anns.append({
                "id": len(anns) + 1, "image_id": lab["index"], "category_id": part["class_id"],
                "segmentation": {"size": [int(v) for v in rle["size"]], "counts": rle["counts"].decode("ascii")},
                "area": int(mask_util.area(rle)), "bbox": [float(v) for v in mask_util.toBbox(rle)],
                "iscrowd": 0, "instance": part["instance"],
            })
    cats = [{"id": int(k), "name": v, "supercategory": "part"} for k, v in sorted(
        manifest.get("classes", {}).items(), key=lambda kv: int(kv[0]))]
    info = {"description": f"binpick synthetic dataset ({manifest.get('format')})",
            "version": manifest.get("binpick_version"), "seed": manifest.get("seed")}
    return {"info": info, "images": images, "annotations": anns, "categories": cats}


def export_coco(dataset_dir: str | Path, out_json: str | Path) -> dict[str, int]:
    """Write the COCO instance JSON of ``dataset_dir`` to ``out_json`` (atomically).

    Returns:
        ``{"images": n, "annotations": n, "categories": n}``.
    """
    d = coco_dict(dataset_dir)
    write_json_atomic(Path(out_json), d)
    return {"images": len(d["images"]), "annotations": len(d["annotations"]), "categories": len(d["categories"])}
