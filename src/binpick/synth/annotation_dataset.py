"""A user's annotated photos → the dataset the cell's bin captures make (seed 002 §3.1–3.2).

The paper labelled its 74 crops with an online tool and drew the masks from the
annotation file with OpenCV; this reads COCO JSON or LabelMe polygon files the
same way into the surface/border masks of :mod:`binpick.synth.border_labels`.
Images without annotations, or that cannot be read, are skipped and counted.

Images may come in any sizes, each keeps its own. The border band is ``border_px``
pixels in every image, or, with ``border_frac``, that share of each image's longer
side: photos of many sizes are brought to one network input, and a band of fixed
pixels would be three times thinner there in a large photo than in a small one.
"""

from __future__ import annotations

import hashlib
import logging
from pathlib import Path

import cv2
import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.errors import ConfigError, DatasetError
from binpick.synth.annotations import PolygonInstance, rasterize, read_coco, read_labelme
from binpick.synth.border_labels import class_names, surface_border_mask
from binpick.synth.writer import label_line

__all__ = ["border_width_px", "import_annotations", "read_annotation_source"]

log = logging.getLogger(__name__)


def read_annotation_source(path: Path) -> dict[str, list[PolygonInstance]]:
    """Image file name → its instances, from a COCO JSON file or a folder of LabelMe JSON files."""
    path = Path(path)
    if path.is_file():
        return read_coco(path)
    if path.is_dir():
        out = {}
        for f in sorted(path.glob("*.json")):
            name, instances = read_labelme(f)
            out[Path(name).name] = instances
        if not out:
            raise DatasetError(f"{path} holds no LabelMe .json files: pass a COCO file or a folder of LabelMe files")
        return out
    raise DatasetError(f"annotations {path} not found: pass a COCO JSON file or a folder of LabelMe JSON files")


def border_width_px(size_wh: tuple[int, int], border_px: int, border_frac: float | None) -> int:
    """The border band of an image of ``size_wh = (W, H)`` pixels: ``border_px``, or ``border_frac`` ×
    ``max(W, H)`` rounded (at least 1 pixel) when ``border_frac`` is given."""
    if border_frac is None:
        return int(border_px)
    return max(1, round(float(border_frac) * max(size_wh)))


def import_annotations(images_dir: Path, annotations: Path, out_dir: Path, classes: tuple[str, ...],
                       border_px: int = 4, border_frac: float | None = None) -> dict:
    """Write ``out_dir`` (images/, masks/, instances/, labels.jsonl, manifest.json) from annotated photos.

    Args:
        border_px: border band width in pixels of every image.
        border_frac: instead, the band as a share of each image's longer side (e.g. 0.012: 8 px of a
            640-pixel-wide photo, 23 px of a 1877-pixel one); None uses ``border_px``.

    Returns the manifest (``n_samples``, ``skipped``: file → reason, ``image_sizes``).
    """
    if not classes:
        raise ConfigError("give the object class names, in label order (classes, e.g. cuboid,octagonal_prism)",
                          setting=("classes", "cuboid,octagonal_prism"), scope="annotations")
    if border_frac is not None and not 0.0 < float(border_frac) < 0.5:
        raise ConfigError(f"border_frac must be a share of the image's longer side in (0, 0.5), got {border_frac}",
                          setting=("border_frac", "0.012"), scope="annotations")
    images_dir, out = Path(images_dir), Path(out_dir)
    class_ids = {c: k + 1 for k, c in enumerate(classes)}
    labels, skipped, sizes = [], {}, set()
    for name, instances in sorted(read_annotation_source(annotations).items()):
        bgr = cv2.imread(str(images_dir / name), cv2.IMREAD_COLOR)
        if bgr is None:
            skipped[name] = "missing or unreadable image"
            continue
        if not instances:
            skipped[name] = "no annotations"
            continue
        ids, inst_class = rasterize(instances, bgr.shape[:2], class_ids)
        size_wh = (int(bgr.shape[1]), int(bgr.shape[0]))
        band = border_width_px(size_wh, border_px, border_frac)
        mask = surface_border_mask(ids, inst_class, len(classes), band)
        sizes.add(size_wh)
        stem = f"{len(labels):06d}"
        write_png_atomic(out / "images" / f"{stem}.png", np.ascontiguousarray(bgr[..., ::-1]))
        write_png_atomic(out / "masks" / f"{stem}.png", mask)
        write_png_atomic(out / "instances" / f"{stem}.png", ids.astype(np.uint16))
        labels.append({"file": f"images/{stem}.png", "mask": f"masks/{stem}.png",
                       "instances": f"instances/{stem}.png", "source": name, "size": list(size_wh),
                       "border_px": band, "instance_class": {str(k): v for k, v in inst_class.items()}})
    for name, why in skipped.items():
        log.warning("%s skipped: %s", name, why)
    if len(sizes) > 1 and border_frac is None:
        log.warning("the images come in %d sizes but the border band is %d px in each: give it as a share of "
                    "the image size (border_frac) so that it is alike at the network's input", len(sizes), border_px)
    if len(labels) < 2:
        raise DatasetError(f"only {len(labels)} usable annotated images in {images_dir} (skipped: {skipped}); "
                           "training needs at least 2")
    body = b"".join(label_line(lb) for lb in labels)
    write_bytes_atomic(out / "labels.jsonl", body)
    n = len(classes)
    manifest = {"format": "binpick-bins/1", "version": __version__, "source": str(annotations),
                "fingerprint": hashlib.sha256(body).hexdigest()[:16], "complete": True, "n_samples": len(labels),
                "skipped": skipped, "classes": {str(k): v for k, v in class_names(list(classes)).items()},
                "classes_by_part": class_ids, "n_object_classes": n, "border_px": border_px,
                "border_frac": border_frac,
                "image_sizes": {"min_wh": [min(w for w, _ in sizes), min(h for _, h in sizes)],
                                "max_wh": [max(w for w, _ in sizes), max(h for _, h in sizes)]},
                "surface_classes": list(range(1, n + 1)), "border_classes": list(range(n + 1, 2 * n + 1))}
    write_json_atomic(out / "manifest.json", manifest)
    return manifest
