"""``binpick bins capture`` → ``binpick train unet`` → the bench's evaluation and tables, on tiny inputs."""

import json

import pytest
from typer.testing import CliRunner

from binpick.bench.unet_watershed_bench import PAPER, evaluate_on_bins
from binpick.bench.unet_watershed_tables import markdown_tables
from binpick.cli.main import app
from binpick.perception.watershed_instances import WatershedConfig


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("unet")
    r = CliRunner().invoke(app, ["bins", "capture", "--out", str(root / "bins"), "--images", "4", "--seed", "3",
                                 "--set", "n_parts=3,6"])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(app, ["train", "unet", "--data", str(root / "bins"), "--out", str(root / "model"),
                                 "--no-progress", "--set", "epochs=1", "--set", "input_size=96,64",
                                 "--set", "val_fraction=0.25", "--set", "threads=1"])
    assert r.exit_code == 0, r.output
    return root


def test_evaluation_reports_iou_and_table2_rows(trained):
    ev = evaluate_on_bins(trained / "model", trained / "bins", WatershedConfig(), min_gt_area_px=300, threads=1)
    assert 0.0 <= ev["miou"] <= 1.0 and 0.0 <= ev["instance_f1"] <= 1.0
    assert len(ev["images"]) == 4 and all({"tp", "fp", "fn", "f1"} <= set(r) for r in ev["images"])
    metrics = json.loads((trained / "model" / "metrics.json").read_text())
    assert metrics["kind"] == "unet" and metrics["metric"] == "val_mean_iou"


def test_tables_put_the_paper_beside_ours():
    res = {"paper": PAPER, "miou_val": 0.8, "miou_test": 0.86, "instance_f1": 0.96, "pick_point_error_mm": 1.2,
           "success_rate": 0.97, "class_accuracy": 1.0,
           "training": {"n_train": 70, "n_val": 4, "input_shape": [3, 304, 384], "params": 485853, "epochs_run": 120,
                        "train_seconds": 600.0},
           "test": {"images": [{"file": "images/000000.png", "tp": 9, "fp": 0, "fn": 1, "f1": 0.947}]},
           "picks": {"attempts": 108, "wall_s_per_pick": 1.0, "sim_s_per_pick": 7.0, "failure_reasons": {}},
           "by_train_size": {"20": {"miou": 0.7, "instance_f1": 0.9, "miou_val": 0.7, "epochs": 444}}}
    md = markdown_tables(res)
    assert "| validation mean IoU | 80.0 % | 83.3 % |" in md and "| instance F1 (Table 2) | 0.960 | 0.95 |" in md
    assert "| 20 | 70.0 % | 0.900 |" in md
