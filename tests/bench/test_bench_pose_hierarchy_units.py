"""``bench pose-hierarchy`` pieces on hand numbers and tiny inputs: eq (7.1), the rates, the tables, the
staged bins, the timings and adaptors on untrained models, and one scenario's picks on ground truth."""

import dataclasses

import numpy as np
import pytest

from binpick.bench.pose_hierarchy_bench import (
    PAPER,
    PoseHierarchyBenchConfig,
    expected_performance,
    headline,
    scenario_picks,
    scenario_rates,
)
from binpick.bench.pose_hierarchy_staging import covered_by_others, stage_bin, surface_samples
from binpick.bench.pose_hierarchy_timings import hog_timings, model_timings, session_memory_mb
from binpick.bench.pose_hierarchy_tables import markdown_tables, write_bench_report
from binpick.cell.interface import Frame
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.geometry.camera import CameraIntrinsics
from binpick.collect.pose_config import DEFAULT_PART


def test_eq_7_1_on_the_thesis_numbers_and_by_hand():
    assert expected_performance(0.98, 0.93, 0.94, 0.7) == pytest.approx(0.7 * 0.98 + 0.94 * 0.3 * 0.93)
    assert round(100 * expected_performance(0.98, 0.93, 0.94), 1) == 94.8  # the thesis's 94.8 %
    assert expected_performance(1.0, 0.5, 0.5, 0.5) == pytest.approx(0.5 + 0.5 * 0.5 * 0.5)
    assert expected_performance(0.9, 0.8, 1.0, 0.0) == pytest.approx(0.8)  # only random parts
    assert expected_performance(None, 0.9, 0.9) is None
    with pytest.raises(ValueError, match="horizontal_share"):
        expected_performance(1.0, 1.0, 1.0, 1.5)


def _rec(success, tilt=0.0, covered=False, iters=2, reason="picked", seed=1, attempt=1):
    return {"success": success, "tilt_deg": tilt, "occluded_at_selection": covered, "aligning_iterations": iters,
            "reason": reason, "seed": seed, "attempt": attempt}


def test_rates_count_scope_selection_and_missed_occlusions():
    recs = [_rec(True, 3.0), _rec(True, 28.0, iters=4), _rec(False, 10.0, True, 10, "no_seal"),
            _rec(False, 20.0, False, 10, "unreachable: not aligned"), _rec(False, 85.0, False, 1, "no_seal"),
            _rec(True, 178.0)]  # upside down but the same part: in scope
    r = scenario_rates(recs, 29.0)
    assert r["attempts"] == 6 and r["in_scope_attempts"] == 5
    assert r["success_rate"] == pytest.approx(3 / 5) and r["success_rate_all"] == pytest.approx(3 / 6)
    assert r["selection_success"] == pytest.approx(5 / 6)
    assert r["occlusion_miss_rate"] == pytest.approx(1 / 3)
    assert r["aligning_iterations_mean"] == pytest.approx(29 / 6)
    assert r["failure_reasons"] == {"no_seal": 2, "unreachable": 1}
    empty = scenario_rates([], 29.0)
    assert empty["success_rate"] is None and empty["occlusion_miss_rate"] is None
    h = headline({"horizontal": {"rates": {"success_rate": 1.0}, "records": [_rec(True)]},
                  "random": {"rates": r, "records": recs}}, 0.7)
    assert h["expected_performance"] == pytest.approx(0.7 + 0.3 * (5 / 6) * (3 / 5))
    assert h["aligning_iterations_mean"] == pytest.approx(31 / 7)


def _result():
    rates = {"attempts": 12, "in_scope_attempts": 11, "success_rate": 0.91, "success_rate_all": 0.9,
             "selection_success": 0.95, "occlusion_miss_rate": 0.5, "aligning_iterations_mean": 3.2,
             "failure_reasons": {"no_seal": 1}}
    scen = {"episodes": 2, "wall_s_per_pick": 9.0, "sim_s_per_pick": 20.0, "rates": rates,
            "leftover_reasons": {"not_found": 1}}
    return {"paper": PAPER, "success_horizontal": 1.0, "success_random": 0.91, "selection_success": 0.95,
            "expected_performance": expected_performance(1.0, 0.91, 0.95), "occlusion_miss_rate": 0.5,
            "aligning_iterations_mean": 3.2,
            "pose_errors": {"n": 60, "normal": {"mean_deg": 4.2, "within_7deg": 0.8},
                            "position": {"mean_mm": 5.1, "within_6mm": 0.7}},
            "detector": {"precision": 0.9, "recall": 0.8, "test_scenes": 2, "train_seconds": 12.0},
            "occlusion_val_accuracy": 0.93, "ms": {"normal": 0.4, "position": 0.41, "occlusion": 0.2},
            "memory_mb": {"normal": 3.0, "position": 3.0, "occlusion": 2.0}, "hog_ms": 420.0,
            "hog_ms_778x583": 610.0, "frame": "640×480",
            "train_seconds": {"hog": 12.0, "normal": 60.0, "position": 66.0, "occlusion": 30.0},
            "training": {k: {"params": 1000} for k in ("normal", "position", "occlusion")},
            "scenarios": {"horizontal": dict(scen), "random": dict(scen)}, "seconds": 100.0}


def test_tables_put_the_thesis_beside_ours(tmp_path):
    md = markdown_tables(_result())
    assert "| success, horizontal parts (11 of 12 attempts) | 100.0 % | 98.0 % (96 trials) |" in md
    assert "| selection phase success (random bins) | 95.0 % | 94.0 % |" in md
    assert "| eq (7.1) whole system, 70% horizontal | 95.9 % | 94.8 % |" in md
    assert "| normal | 0.40 / 53 | 3 / 166 | 1.0 min (2-core CPU) / ≈ 14 h | 1000 |" in md
    assert "Failed attempts: no_seal 1" in md
    md_path, html_path = write_bench_report(_result(), tmp_path)
    assert md_path.read_text() == md and "<svg" in html_path.read_text()
    empty = dict(_result(), success_random=None, expected_performance=None, occlusion_miss_rate=None)
    assert "| success, random parts ≤ 29° (11 of 12 attempts) | – |" in markdown_tables(empty)


def test_quick_config_is_small_and_overridable():
    from binpick.config_override import apply_overrides

    q = PoseHierarchyBenchConfig.quick()
    assert q.episodes * q.parts_per_bin <= 10 and q.recipe.onboarding.pose_capture.n_samples <= 600
    full = PoseHierarchyBenchConfig()
    assert full.episodes * full.parts_per_bin >= 100 and full.recipe.onboarding.pose_capture.n_samples == 1726
    assert apply_overrides(q, ["episodes=1", "recipe.controller.delta_m=0.35"]).recipe.controller.delta_m == 0.35
    both = apply_overrides(q, ["cameras.models=truth", "onboard_cameras=calibrated"])
    assert both.cameras.models == "truth" and both.onboard_cameras == "calibrated"
    from binpick.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="calibrated, same, truth"):
        apply_overrides(q, ["onboard_cameras=measured"])


def test_surface_samples_cover_the_faces():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    pts = surface_samples(v, np.array([[0, 1, 2]]), steps=2)
    assert len(pts) == 6 and {tuple(p) for p in np.round(pts, 9)} >= {(0.5, 0.5, 0.0), (0.0, 0.0, 0.0)}


def test_staged_bins_lie_flat_or_on_each_other():
    cell = SimCell(SimCellConfig(parts=(DEFAULT_PART,), n_parts=4, seed=7))
    stage_bin(cell, np.random.default_rng(0), 0.0, settle_s=0.5)
    tilts = [np.degrees(np.arccos(np.clip(p.T_world_part[2, 2], -1, 1))) for p in cell.part_states()]
    assert max(tilts) < 2.0 and not any(covered_by_others(cell, p) for p in cell.parts_in_bin())
    stage_bin(cell, np.random.default_rng(1), 0.5)
    assert any(covered_by_others(cell, p) for p in cell.parts_in_bin())  # two laid on the first layer


@pytest.fixture(scope="module")
def untrained(tmp_path_factory):
    """The three CNNs, untrained, saved and exported as training leaves them."""
    import torch

    from binpick.models.onnx_export import ONNX_FILE, export_onnx
    from binpick.models.registry import build_model
    from binpick.models.storage import save_model

    root = tmp_path_factory.mktemp("cnns")
    dirs = {}
    for name, size in (("normal", 64), ("position", 64), ("occlusion", 32)):
        torch.manual_seed(0)
        model = build_model(name, input_size=size).eval()
        save_model(model, root / name, (3, size, size))
        export_onnx(model, root / name / ONNX_FILE, (3, size, size))
        dirs[name] = root / name
    return dirs


def test_timings_and_adaptors_on_untrained_models(untrained, tmp_path):
    from binpick.models.predictor import Predictor
    from binpick.perception.hog_detector import HogConfig, HogDetector, save_detector
    from binpick.perception.occlusion_pairs import OCCLUSION_LABELS
    from binpick.perception.pose_estimate import PoseEstimator
    from binpick.recipes.pose_hierarchy import cnn_estimate, cnn_occlusion, hog_detect

    t = model_timings(untrained, repeats=3, memory=False)
    assert set(t) == {"normal", "position", "occlusion"} and all(v["ms"] > 0 for v in t.values())
    assert 0 < session_memory_mb(untrained["occlusion"]) < 500  # a fresh process: the session's own memory
    rng = np.random.default_rng(0)
    frame = Frame("wrist_center", rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), None,
                  CameraIntrinsics(640, 480, 514.7, 514.7, 319.5, 239.5, (0.0,) * 5), np.eye(4), 0.0)
    cfg = HogConfig(min_window_px=96.0, max_window_px=120.0, score_threshold=-1e9)
    det = HogDetector(cfg, rng.normal(0, 0.01, cfg.descriptor_size), 0.0)
    save_detector(det, tmp_path / "detector.json")
    h = hog_timings(tmp_path / "detector.json", frame.rgb, repeats=1)
    assert h["hog_ms"] > 0 and h["hog_ms_778x583"] > 0 and h["frame"] == "640×480"
    boxes = hog_detect(det)(frame)[:3]
    assert boxes.shape == (3, 4) and np.allclose(boxes[:, 2], boxes[:, 3])
    estimates = cnn_estimate(PoseEstimator.load(untrained["normal"], untrained["position"]))(frame, boxes)
    assert len(estimates) == 3  # a pose or None per box
    label = cnn_occlusion(Predictor.load(untrained["occlusion"]))(frame, boxes[0], boxes[0] + [40, 0, 0, 0])
    assert label in OCCLUSION_LABELS


def test_a_scenario_on_ground_truth_picks_and_scores_every_attempt():
    cfg = dataclasses.replace(PoseHierarchyBenchConfig(), episodes=1, parts_per_bin=2, perception="truth",
                              lights=("strong",))
    cfg = dataclasses.replace(cfg, recipe=dataclasses.replace(cfg.recipe, loop=dataclasses.replace(
        cfg.recipe.loop, max_attempts=3)))
    s = scenario_picks(cfg, None, "horizontal", 0.0, seed=11)
    assert s["picked"] == 2 and s["rates"]["success_rate"] == 1.0, s["rates"]
    recs = [r for r in s["records"] if r["executed"]]
    assert all(r["occluded_at_selection"] is False and 1 <= r["aligning_iterations"] <= 10 for r in recs)
    assert s["rates"]["selection_success"] == 1.0 and s["aligning_iterations_mean"] is not None


def test_recipe_is_registered_and_leaves_an_upside_down_part_with_its_reason():
    from binpick.bench.pose_hierarchy_staging import TruthPerception
    from binpick.bench.truth_report import truth_outcome
    from binpick.cell.sim.staging import pose_part
    from binpick.collect.pose_staging import resting_pose
    from binpick.geometry.transforms import rotation_about_axis
    from binpick.pipeline.loop import run_pipeline
    from binpick.recipes.pose_hierarchy import PoseHierarchyRecipeConfig, build_pipeline
    from binpick.recipes.registry import get_recipe

    assert get_recipe("pose-hierarchy").default_parts == (DEFAULT_PART,)
    cell = SimCell(SimCellConfig(parts=(DEFAULT_PART,), n_parts=2, seed=5))
    verts = cell.part_types[cell.part_kind[1]].visual_vertices
    floor = cell.config.bin.floor_thickness_m
    pose_part(cell, 1, resting_pose(verts, rotation_about_axis(np.array([1.0, 0, 0]), np.pi), (0.40, 0.0), floor))
    pose_part(cell, 2, resting_pose(verts, np.eye(3), (0.52, 0.05), floor))
    cell.wait(0.4)
    cfg = PoseHierarchyRecipeConfig()
    cfg = dataclasses.replace(cfg, loop=dataclasses.replace(cfg.loop, max_attempts=3))
    run = run_pipeline(cell, build_pipeline(cell, None, cfg, **TruthPerception(cell).callables()))
    assert run.picked == 1 and run.attempts == 1
    assert [r for r in run.records if r.success][0].metrics["align"]["aligning_iterations"] >= 1
    upside = [r for r in run.records if r.reason.startswith("upside_down")]
    assert upside and not upside[0].executed
    out = truth_outcome(cell, run)
    assert out["remaining"] == 1 and list(out["leftover"]) == ["1"]
