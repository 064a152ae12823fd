"""`bench selfsup-grasp`'s tables and page from a result of the bench's shape."""

from binpick.bench.selfsup_grasp_bench import PAPER, SelfSupGraspBenchConfig, table_rows
from binpick.bench.selfsup_grasp_tables import markdown_tables, write_bench_report


def _result() -> dict:
    rows = table_rows([(5.0, 10.0), (40.0, 5.0)], 30.0, 20.0)
    return {"paper": PAPER, "table3": {str(k): {"sampling": m, **rows} for k, m in enumerate(("image", "box", "contour"), 1)},
            "table4": {50: {**rows, "seconds": 0.02}, 200: {**rows, "seconds": 0.09}},
            "ap": {"segm_ap": 0.7, "segm_ap50": 0.95, "bbox_ap": 0.8, "bbox_ap50": 0.97, "n_images": 3}, "mask_ap": 0.7,
            "attempts": {"attempts": 10, "n_samples": 8, "successes": 5, "skipped": {"unreachable": 2}},
            "picks": {"attempts": 4, "failure_reasons": {"no_grip": 1}}, "grasp_success": 0.75,
            "inference_s_200": 0.09, "table_targets": 2, "targets_without_known_grasp": 0}


def test_tables_and_page(tmp_path):
    md = markdown_tables(_result())
    assert "Method (3) contour (2 parts)" in md and "| 200 |" in md and "75.0 %" in md and "no_grip 1" in md
    md_path, html_path = write_bench_report(_result(), tmp_path)
    assert md_path.read_text() == md and "<svg" in html_path.read_text()


def test_quick_is_small_and_full_has_100_attempts():
    q, full = SelfSupGraspBenchConfig.quick(), SelfSupGraspBenchConfig()
    assert q.recipe.onboarding.attempts.n_attempts < full.recipe.onboarding.attempts.n_attempts
    assert full.pick_episodes * full.pick_parts * 0.7 >= 100 and full.table3_patches == 200
