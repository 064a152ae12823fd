"""The demo's report.html: every section present, images copied beside it."""

import json

import numpy as np

from binpick.atomic_io import write_png_atomic
from binpick.recipes.report import svg_curves, write_report
from binpick.recipes.two_level_models import ModelSet


def _models(root):
    photos = root / "photos"
    write_png_atomic(photos / "backgrounds/overhead/strong.png", np.zeros((8, 8, 3), np.uint8))
    write_png_atomic(photos / "parts/cuboid/overhead_strong.png", np.full((8, 8, 3), 200, np.uint8))
    ms = ModelSet(root, photos, root / "loc/model", root / "seg/model", root / "o.yaml", root / "w.yaml")
    for d in (ms.locator, ms.segmenter):
        d.mkdir(parents=True)
        (d / "history.json").write_text(json.dumps(
            [{"epoch": i, "train_loss": 1 / i, "val_loss": 1.2 / i, "val_px_error": 9 / i} for i in (1, 2, 3)]))
    write_png_atomic(ms.segmenter_data / "images/000000.png", np.zeros((8, 8, 3), np.uint8))
    write_png_atomic(ms.segmenter_data / "masks/000000.png", np.ones((8, 8), np.uint8))
    return ms


def test_report_has_every_section_and_its_images(tmp_path):
    ms = _models(tmp_path / "cache")
    result = {"summary": {"picked": 1, "attempts": 2, "remaining": 0, "wall_s_per_pick": 1.0, "iterations_mean": 2.0,
                          "iterations_max": 3, "first_level_error_mm_mean": 4.0},
              "records": [{"attempt": 1, "part_name": "cuboid", "reason": "picked", "success": True, "iterations": 2},
                          {"attempt": 2, "part_name": "cuboid", "reason": "no_seal", "success": False}]}
    out = write_report(tmp_path / "run", ms, result, {"first_level_fix": np.zeros((4, 4, 3), np.uint8)},
                       {"picking": 12.0})
    html = out.read_text()
    for section in ("1. Photos", "2. Synthetic training data", "3. Training", "4. Detection", "5. Picks"):
        assert section in html
    assert "no_seal" in html and html.count("<polyline") == 6  # 3 curves per network
    for name in ("bg_overhead.png", "part_cuboid.png", "overlay_first_level_fix.png", "synth2_0.png", "mask2_0.png"):
        assert (tmp_path / "run/assets" / name).is_file()


def test_svg_curves_scale_each_series():
    svg = svg_curves({"loss": [3.0, 2.0, 1.0], "empty": []}, "t")
    assert svg.count("<polyline") == 1 and "3 → 1" in svg


def test_a_report_without_training_has_its_overlay_and_picks(tmp_path):
    from binpick.recipes.report import write_pick_report

    result = {"records": [{"attempt": 1, "part_name": "cube", "reason": "picked", "success": True, "score": 0.93},
                          {"attempt": 2, "part_name": "cuboid", "reason": "no_seal", "success": False, "score": 0.71}]}
    page = write_pick_report(tmp_path, result, {"overhead_candidates": np.zeros((6, 8, 3), np.uint8)},
                             {"picking": 12.0}, "binpick demo", "picked 1 of 2")
    html = page.read_text()
    assert "picked 1 of 2" in html and "assets/overlay_overhead_candidates.png" in html
    assert (tmp_path / "assets/overlay_overhead_candidates.png").exists()
    assert "<th>score</th>" in html and "<th>iterations</th>" not in html  # only the columns the records have
    assert html.count("<tr") == 3
