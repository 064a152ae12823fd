"""``binpick bins import`` → ``binpick train unet`` → ``binpick eval segmentation`` on LabelMe photos of
mixed sizes (synthesised here, so the test always runs), and on LabelMe's own examples where present."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from binpick.cli.main import app

SIZES = [(160, 88), (240, 180), (320, 176), (200, 150), (176, 132), (288, 162)]  # (W, H): 16:9 and 4:3
SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
LABELME_EXAMPLES = SHARED / "labelme-examples" / "examples" / "instance_segmentation" / "data_annotated"


def _octagon(cx, cy, r):
    a = np.arange(8) * np.pi / 4 + np.pi / 8
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def _photos(folder: Path, rng: np.random.Generator) -> None:
    """Bin photos of bright cubes and octagonal prisms on a dark floor, 3 to 5 per image, parts at
    about the same share of the image whatever its size, with their LabelMe polygons."""
    folder.mkdir()
    for i, (w, h) in enumerate(SIZES):
        img = np.full((h, w, 3), (40, 30, 25), np.uint8)
        img += rng.integers(0, 12, img.shape, dtype=np.uint8)
        shapes = []
        r = 0.09 * min(w, h) * 1.6
        for k in range(3 + i % 3):
            cx, cy = (k + 0.7) * w / (3 + i % 3 + 0.4), h * (0.35 + 0.3 * (k % 2))
            if k % 2 == 0:
                pts = cv2.boxPoints(((cx, cy), (1.5 * r, 1.5 * r), float(rng.uniform(0, 90))))
                label, colour = "cube", (60, 200, 240)
            else:
                pts = _octagon(cx, cy, 0.8 * r)
                label, colour = "prism", (90, 230, 90)
            cv2.fillPoly(img, [np.round(pts).astype(np.int32)], colour)
            shapes.append({"label": label, "points": np.round(pts, 1).tolist(), "shape_type": "polygon",
                           "group_id": None})
        name = f"photo_{i}.png"
        cv2.imwrite(str(folder / name), img)
        (folder / f"photo_{i}.json").write_text(json.dumps({"imagePath": name, "shapes": shapes,
                                                            "imageWidth": w, "imageHeight": h}))


def test_import_train_eval_on_photos_of_mixed_sizes(tmp_path):
    _photos(tmp_path / "photos", np.random.default_rng(0))
    run = CliRunner()
    r = run.invoke(app, ["bins", "import", "--images", str(tmp_path / "photos"), "--annotations",
                         str(tmp_path / "photos"), "--out", str(tmp_path / "bins"), "--classes", "cube,prism",
                         "--border-frac", "0.02"])
    assert r.exit_code == 0, r.output
    manifest = json.loads((tmp_path / "bins" / "manifest.json").read_text())
    assert manifest["n_samples"] == len(SIZES) and manifest["image_sizes"] == {"min_wh": [160, 88],
                                                                               "max_wh": [320, 180]}
    lines = [json.loads(x) for x in (tmp_path / "bins" / "labels.jsonl").read_text().splitlines()]
    assert {tuple(x["size"]) for x in lines} == set(SIZES)
    assert [x["border_px"] for x in lines] == [max(1, round(0.02 * max(s))) for s in SIZES]
    for x in lines:  # every image keeps its own size, its labels too
        img = cv2.imread(str(tmp_path / "bins" / x["file"]))
        mask = cv2.imread(str(tmp_path / "bins" / x["mask"]), cv2.IMREAD_UNCHANGED)
        assert img.shape[:2] == mask.shape == tuple(x["size"][::-1])
    r = run.invoke(app, ["train", "unet", "--data", str(tmp_path / "bins"), "--out", str(tmp_path / "model"),
                         "--no-progress", "--set", "epochs=3", "--set", "input_size=64,48", "--set", "batch_size=5",
                         "--set", "val_fraction=0.2", "--set", "threads=1", "--set", "lr=0.01"])
    assert r.exit_code == 0, r.output
    train_cfg = json.loads((tmp_path / "model" / "train_config.json").read_text())
    assert train_cfg["extras"]["resize"] == "letterbox"  # mixed sizes: aspect kept
    out = tmp_path / "eval.json"
    r = run.invoke(app, ["eval", "segmentation", "--model", str(tmp_path / "model"), "--data",
                         str(tmp_path / "bins"), "--json", str(out), "--set", "threads=1",
                         "--set", "min_gt_area_px=0"])
    assert r.exit_code == 0, r.output
    assert "images scored" in r.output and "instance F1" in r.output
    ev = json.loads(out.read_text())
    for key in ("foreground_iou", "mean_iou", "iou_per_class", "iou_per_object_class", "instance_f1",
                "instance_f1_agnostic", "instances", "instances_agnostic", "mask_ap", "mask_ap_agnostic",
                "images_scored", "images_skipped", "images", "image_sizes", "resize", "config"):
        assert key in ev, key
    assert ev["images_scored"] == len(SIZES) and ev["images_skipped"] == {} and ev["resize"] == "letterbox"
    assert ev["image_sizes"] == {"min_wh": [160, 88], "max_wh": [320, 180]}
    assert set(ev["iou_per_object_class"]) == {"cube", "prism"}
    assert set(ev["iou_per_class"]) == {"background", "cube surface", "prism surface", "cube border",
                                        "prism border"}
    assert 0.0 <= ev["mean_iou"] <= 1.0 and 0.0 <= ev["foreground_iou"] <= 1.0
    assert 0.0 <= ev["instance_f1"] <= ev["instance_f1_agnostic"] + 1e-9 <= 1.0 + 1e-9
    n_parts = sum(3 + i % 3 for i in range(len(SIZES)))
    for counts in (ev["instances"], ev["instances_agnostic"]):
        assert counts["tp"] + counts["fn"] == n_parts and counts["fp"] >= 0
    assert {"segm_ap", "segm_ap50", "bbox_ap"} <= set(ev["mask_ap"])
    assert [row["size_wh"] for row in ev["images"]] == [list(s) for s in SIZES]


def test_a_damaged_image_is_skipped_with_its_reason(tmp_path):
    _photos(tmp_path / "photos", np.random.default_rng(1))
    run = CliRunner()
    r = run.invoke(app, ["bins", "import", "--images", str(tmp_path / "photos"), "--annotations",
                         str(tmp_path / "photos"), "--out", str(tmp_path / "bins"), "--classes", "cube,prism"])
    assert r.exit_code == 0, r.output
    r = run.invoke(app, ["train", "unet", "--data", str(tmp_path / "bins"), "--out", str(tmp_path / "model"),
                         "--no-progress", "--set", "epochs=1", "--set", "input_size=64,48", "--set", "threads=1"])
    assert r.exit_code == 0, r.output
    (tmp_path / "bins" / "images" / "000002.png").write_bytes(b"not a png")
    r = run.invoke(app, ["eval", "segmentation", "--model", str(tmp_path / "model"), "--data",
                         str(tmp_path / "bins"), "--json", str(tmp_path / "e.json"), "--no-progress",
                         "--set", "threads=1", "--set", "mask_ap=false", "--set", "watershed.mode=per_class"])
    assert r.exit_code == 0, r.output
    ev = json.loads((tmp_path / "e.json").read_text())
    assert ev["images_scored"] == len(SIZES) - 1 and ev["mask_ap"] is None
    assert ev["images_skipped"] == {"images/000002.png": "missing or unreadable image"}
    assert ev["config"]["watershed"]["mode"] == "per_class"
    r = run.invoke(app, ["eval", "segmentation", "--model", str(tmp_path / "nowhere"), "--data",
                         str(tmp_path / "bins")])
    assert r.exit_code == 2 and "error:" in r.output


@pytest.mark.skipif(not LABELME_EXAMPLES.is_dir(), reason="LabelMe's example photos are not here")
def test_labelme_examples_of_mixed_sizes_import_and_score(tmp_path):
    """Real LabelMe files (VOC photos of 500×338 and 500×375): the round trip runs, every image is scored."""
    run = CliRunner()
    r = run.invoke(app, ["bins", "import", "--images", str(LABELME_EXAMPLES), "--annotations", str(LABELME_EXAMPLES),
                         "--out", str(tmp_path / "bins"), "--classes", "person,bus,car,bottle,chair,sofa",
                         "--border-frac", "0.01"])  # and LabelMe's __ignore__ regions: no class, not scored
    assert r.exit_code == 0, r.output
    r = run.invoke(app, ["train", "unet", "--data", str(tmp_path / "bins"), "--out", str(tmp_path / "model"),
                         "--no-progress", "--set", "epochs=1", "--set", "input_size=64,48", "--set", "threads=1"])
    assert r.exit_code == 0, r.output
    r = run.invoke(app, ["eval", "segmentation", "--model", str(tmp_path / "model"), "--data",
                         str(tmp_path / "bins"), "--json", str(tmp_path / "e.json"), "--set", "threads=1"])
    assert r.exit_code == 0, r.output
    ev = json.loads((tmp_path / "e.json").read_text())
    assert ev["images_scored"] == json.loads((tmp_path / "bins" / "manifest.json").read_text())["n_samples"]
