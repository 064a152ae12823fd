"""Recipe unet-watershed, driven by the true class map: instances → depth pick points → sorted picks."""

import dataclasses

import numpy as np
import pytest

from binpick.bench.recipe_picks import flat_record
from binpick.bench.scorers import UNetScorer
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.stager import SimLabels
from binpick.collect.bin_captures import (
    BinCaptureConfig,
    capture_bins,
    capture_roi,
    part_classes,
)
from binpick.perception.bin_roi import crop_padded
from binpick.pipeline.loop import run_pipeline
from binpick.recipes.registry import get_recipe
from binpick.recipes.unet_models import UNetModel
from binpick.recipes.unet_watershed import UNetWatershedConfig, build_pipeline
from binpick.stages.suction import sort_place_xy
from binpick.synth.border_labels import surface_border_mask
from binpick.wiring.sim import sim_workcell

PARTS = ("cuboid", "octagonal_prism")


def test_classes_go_to_their_own_slot_of_the_tray():
    assert sort_place_xy((0.05, 0.5), 1, 2, 0.15) == pytest.approx((-0.025, 0.5))
    assert sort_place_xy((0.05, 0.5), 2, 2, 0.15) == pytest.approx((0.125, 0.5))
    assert sort_place_xy((0.05, 0.5), 1, 1, 0.15) == pytest.approx((0.05, 0.5))


def test_recipe_is_registered_with_the_papers_parts():
    assert get_recipe("unet-watershed").default_parts == PARTS


def _true_classifier(cell: SimCell, border_px: int):
    """What a perfect U-Net would say: the cell's instance masks as surface/border classes."""
    roi = capture_roi(cell.describe().bin, cell.capture("overhead"))
    classes = part_classes(SimLabels(cell))

    def classify(rgb_crop):
        ids = crop_padded(cell.render_truth("overhead")["instances"], roi).astype(np.int32)
        names = {p.id: p.name for p in cell.part_states()}
        inst = {int(i): classes[names[int(i)]] for i in np.unique(ids) if i > 0}
        assert rgb_crop.shape[:2] == ids.shape
        return surface_border_mask(ids, inst, len(classes), border_px)

    return classify


def test_true_classes_empty_a_small_bin_into_sorted_slots(tmp_path):
    caps = capture_bins(tmp_path / "model" / "captures", sim_workcell(SimCellConfig(parts=PARTS)),
                        BinCaptureConfig(n_images=1, n_parts=(2, 2)))
    assert caps == tmp_path / "model" / "captures"
    model = UNetModel(tmp_path / "model")
    cell = SimCell(SimCellConfig(parts=PARTS, n_parts=4, seed=11))
    cfg = dataclasses.replace(UNetWatershedConfig(), loop=dataclasses.replace(UNetWatershedConfig().loop,
                                                                             max_attempts=6))
    places = []  # tool positions at the tray's release height, in order
    move = cell.move_tool
    cell.move_tool = lambda T, *a, **k: (places.append(tuple(T[:2, 3])) if abs(T[2, 3] - cfg.pick.place_z_m) < 1e-9
                                         else None, move(T, *a, **k))[1]
    run = run_pipeline(cell, build_pipeline(cell, model, cfg, classify=_true_classifier(cell, 4)),
                       [UNetScorer(cell, model.class_of_part, cfg.points)])
    assert run.picked >= 3, run.failure_reasons()
    assert run.stop_reason == "bin_empty" or len(cell.parts_in_bin()) > 0
    picked = [flat_record(r) for r in run.records if r.success]
    assert all(r["class_correct"] for r in picked)
    # exact masks; the depth through the cell's sensor model (holes, flying pixels, quantisation) against
    # the ideal render's: a few millimetres (ideal depth: under 2 mm, rounding alone)
    assert max(r["pick_point_error_mm"] for r in picked) < 5.0
    # sorted: each delivered part was released over its class's slot of the tray
    slot = {name: sort_place_xy(cfg.pick.place_xy_m, k, 2, cfg.sort_spacing_m) for k, name in enumerate(PARTS, 1)}
    np.testing.assert_allclose(places, [slot[r["part_name"]] for r in picked], atol=1e-9)
