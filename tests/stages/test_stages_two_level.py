"""Seed 000's stages in the cell: the first level's relook after the pair saw nothing, the scan fallback,
and the second looks from shifted views.

The networks are replaced by scripted first-level answers and the cell's own instance masks, so that these
tests check the stages and the loop alone.
"""

import dataclasses

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.control.two_level import TwoLevelConfig
from binpick.errors import ConfigError
from binpick.geometry.camera import project_points
from binpick.geometry.transforms import invert_T, transform_points
from binpick.pipeline.avoid import AvoidConfig
from binpick.pipeline.loop import run_pipeline
from binpick.pipeline.pipeline import LoopConfig, Pipeline
from binpick.stages.overhead_fix import FirstLevel
from binpick.stages.stereo_servo import StereoServo
from binpick.stages.suction import SuctionPick
from binpick.synth.grid import pixels_to_mn

CUBOID_TOP_Z_M = 0.045  # the bin floor (1 cm) plus the cuboid's 35 mm, lying flat


class _TruthSegmenter:
    """The part mask of the camera whose frame was last captured with exactly this image."""

    def __init__(self, cell: SimCell) -> None:
        self.cell, self.frames = cell, {}
        capture = cell.capture

        def spy(camera):
            f = capture(camera)
            self.frames[id(f.rgb)] = camera
            return f

        cell.capture = spy

    def __call__(self, rgb):
        return (self.cell.render_truth(self.frames[id(rgb)])["instances"] > 0).astype(np.float32)


def _mn_of(cell: SimCell, point_world: np.ndarray) -> tuple[float, float]:
    f = cell.capture("overhead")
    uv = project_points(transform_points(invert_T(f.T_base_camera), point_world[None]), f.intrinsics)[0]
    return pixels_to_mn(uv[0], uv[1], f.intrinsics.width, f.intrinsics.height)


def _pipeline(cell, locate, cfg, looks=5, background=None):
    seg = _TruthSegmenter(cell)
    bin_box = next(b for n, b in cell.workspace.low_zones if n == "bin")
    first = FirstLevel(locate, seg, cfg, bin_box, background)
    loop = LoopConfig(max_attempts=1, max_idle_cycles=1, looks_per_cycle=looks,
                      avoid=AvoidConfig(radius_m=0.035, cycles=4, policy="keep"))
    return Pipeline("two-level", first, SuctionPick(cfg.pick), (StereoServo(seg, cfg),), None, loop)


@pytest.fixture(scope="module")
def cell():
    c = SimCell(SimCellConfig(parts=("cuboid",), n_parts=1, seed=3))
    c.place_part(1, (0.62, 0.12))
    c.wait(0.5)
    return c


def test_part_not_in_view_retracts_and_looks_again_with_the_spot_masked(cell):
    part_xy = cell.part_states()[0].T_world_part[:2, 3]
    wrong = _mn_of(cell, np.array([0.27, -0.16, 0.02]))  # an empty corner of the bin
    right = _mn_of(cell, np.r_[part_xy, 0.02])
    calls = []

    def locate(rgb):  # answers the empty corner until the first look is over
        calls.append(rgb)
        return right if len(calls) > 5 else wrong

    cfg = TwoLevelConfig(plane_z_m=CUBOID_TOP_Z_M)
    run = run_pipeline(cell, _pipeline(cell, locate, cfg, background=np.zeros((480, 640, 3), np.uint8)))
    rejected, picked = run.records
    assert rejected.cycle == picked.cycle == 1 and not rejected.executed
    assert rejected.reason.startswith("not_in_view")
    assert np.linalg.norm(np.asarray(rejected.candidate["point_base_m"][:2]) - [0.27, -0.16]) < 0.02
    assert picked.success, picked.reason
    assert 1 <= picked.metrics["stereo_servo"]["iterations"] <= 8
    assert picked.metrics["first_level"]["looks"] == 2  # the cycle's looks add up
    assert cell.part_states()[0].status == "in_tray"


def test_nothing_found_anywhere_gives_up_after_the_looks_of_a_cycle():
    cell = SimCell(SimCellConfig(parts=("cuboid",), n_parts=0, seed=0))
    empty = _mn_of(cell, np.array([0.45, 0.0, 0.02]))
    run = run_pipeline(cell, _pipeline(cell, lambda rgb: empty, TwoLevelConfig(plane_z_m=CUBOID_TOP_Z_M), looks=2))
    assert run.attempts == 0 and len(run.records) == 2
    assert all(r.reason.startswith("not_in_view") for r in run.records)
    # the second fix repeats the first spot: the pair looked at a scan point over the bin instead
    first, second = (np.asarray(r.candidate["point_base_m"][:2]) for r in run.records)
    assert np.linalg.norm(first - second) > 0.05


def _tilted(est):
    """``est`` with its normal leaned 20° about base x (what a bad pair view gives)."""
    a = np.radians(20.0)
    return dataclasses.replace(est, normal_base=np.array([0.0, -np.sin(a), np.cos(a)]))


def _plane_too_high(est):
    """``est`` on a plane 20 mm above where its centroids meet (a face the dense disparity matched wrongly)."""
    return dataclasses.replace(est, point_base_m=est.point_base_m + [0.0, 0.0, 0.02])


@pytest.mark.parametrize("second_look_m, bad_view",
                         [(0.04, _tilted), (0.0, _tilted), (0.04, _plane_too_high), (0.0, _plane_too_high)])
def test_a_doubtful_estimate_is_looked_at_again_from_shifted_views(second_look_m, bad_view):
    cell = SimCell(SimCellConfig(parts=("cuboid",), n_parts=1, seed=3))
    cell.place_part(1, (0.55, -0.05))
    cell.wait(0.5)
    part_mn = _mn_of(cell, np.r_[cell.part_states()[0].T_world_part[:2, 3], 0.02])
    cfg = TwoLevelConfig(plane_z_m=CUBOID_TOP_Z_M, second_look_m=second_look_m)
    pipeline = _pipeline(cell, lambda rgb: part_mn, cfg, looks=1)
    servo = pipeline.refine[0]
    stereo, views = servo.stereo, []

    def centred_views_lean(ctx, expected_base_m=None):  # only the view from straight above the part is bad
        views.append(expected_base_m)
        est = stereo(ctx, expected_base_m)
        return bad_view(est) if est is not None and expected_base_m is None else est

    servo.stereo = centred_views_lean
    rec = run_pipeline(cell, pipeline).records[0]
    if second_look_m:
        assert rec.success, rec.reason
        assert any(v is not None for v in views)  # looked again, at the estimate
        assert rec.metrics["stereo_servo"]["iterations"] >= 2  # the servo's view and at least one shifted one
    elif bad_view is _plane_too_high:  # no other view: the first estimate, pickable, stands
        assert rec.success, rec.reason
        assert all(v is None for v in views)
    else:
        assert not rec.executed and rec.reason.startswith("not_in_view")
        assert all(v is None for v in views)


def test_the_first_level_needs_its_working_plane():
    with pytest.raises(ConfigError, match="plane_z_m"):
        FirstLevel(lambda rgb: (0.5, 0.5), lambda rgb: None, TwoLevelConfig(), None)
