"""Seed 001's stages in the cell (Alg 1–5 in the pick loop), with perception replaced by the cell's ground
truth: detections are the true instance masks' boxes, poses the true top-face centres and normals, and the
occlusion answers the cell's own occlusion relations (the bench's ``TruthPerception``), so that these tests
check the stages and the loop alone: picks, the 3 × 10 limits and the unreachable path, upside-down parts,
the occlusion filter."""

import dataclasses

import numpy as np

from binpick.bench.pose_hierarchy_staging import TruthPerception
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import FaultConfig, SimCellConfig
from binpick.cell.sim.staging import pose_part
from binpick.collect.pose_config import DEFAULT_PART
from binpick.collect.pose_staging import resting_pose
from binpick.geometry.transforms import rotation_about_axis
from binpick.pipeline.avoid import AvoidList
from binpick.pipeline.loop import run_pipeline
from binpick.pipeline.stages import StageContext
from binpick.recipes.pose_hierarchy import PoseHierarchyRecipeConfig, build_pipeline


def _flat_cell(xys, seed: int = 3, faults: FaultConfig | None = None, flipped: tuple[int, ...] = ()) -> SimCell:
    """Octagonal prisms lying flat (or upside down) at ``xys``, settled."""
    cell = SimCell(SimCellConfig(parts=(DEFAULT_PART,), n_parts=len(xys), seed=seed, faults=faults or FaultConfig()))
    for pid, xy in enumerate(xys, start=1):
        R = rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.pi) if pid in flipped else np.eye(3)
        geo = cell.part_types[cell.part_kind[pid]]
        pose_part(cell, pid, resting_pose(geo.visual_vertices, R, xy, cell.config.bin.floor_thickness_m))
    cell.wait(0.4)
    return cell


def _pipeline(cell: SimCell, eyes: TruthPerception, max_attempts: int = 4, **kw):
    estimate, occlusion = kw.pop("estimate", eyes.estimate), kw.pop("occlusion", eyes.occlusion)
    cfg = PoseHierarchyRecipeConfig()
    cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, **kw),
                              loop=dataclasses.replace(cfg.loop, max_attempts=max_attempts))
    return build_pipeline(cell, None, cfg, detect=eyes.detect, estimate=estimate, occlusion=occlusion)


def _status(cell: SimCell) -> dict[int, str]:
    return {p.id: p.status for p in cell.part_states()}


def test_truth_perception_picks_every_part():
    cell = _flat_cell([(0.40, -0.06), (0.53, 0.07)])
    run = run_pipeline(cell, _pipeline(cell, TruthPerception(cell)))
    picked = [r for r in run.records if r.success]
    assert len(picked) == 2, [r.reason for r in run.records]
    assert set(_status(cell).values()) == {"in_tray"}
    for r in picked:  # exact poses: aligned at the second look (the first one is from 0.6 m above)
        assert r.tries == 1 and r.metrics["align"]["tries"] == 1 and 1 <= r.metrics["align"]["aligning_iterations"] <= 3
    assert run.stop_reason == "bin_empty"  # Alg 1 ends when FindObject finds nothing (no reference: perception)


def test_estimates_that_never_converge_stop_after_3_tries_of_10_iterations():
    cell = _flat_cell([(0.45, 0.0)])
    eyes = TruthPerception(cell)
    calls = []

    def wobbly(frame, boxes):  # the true origin, the normal tilted ±12° in turn: never settles
        calls.append(1)
        R = rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.radians(12.0 if len(calls) % 2 else -12.0))
        return [dataclasses.replace(e, normal_base=R @ e.normal_base) for e in eyes.estimate(frame, boxes)]

    suction = []
    set_suction = cell.set_suction
    cell.set_suction = lambda on: (suction.append(on), set_suction(on))[1]
    run = run_pipeline(cell, _pipeline(cell, eyes, estimate=wobbly))
    r = run.records[0]
    assert not r.executed and r.reason.startswith("unreachable"), r.reason
    assert r.metrics["align"]["tries"] == 3 and r.metrics["align"]["aligning_iterations"] == 30
    assert True not in suction  # no grasp was tried
    assert _status(cell) == {1: "in_bin"}
    assert len(run.records) == 1 and run.stop_reason == "nothing_pickable"  # the spot is not selected again


def test_failed_grasps_are_retried_up_to_three_times():
    cell = _flat_cell([(0.45, 0.02)], faults=FaultConfig(suction_failure_rate=1.0))
    run = run_pipeline(cell, _pipeline(cell, TruthPerception(cell), max_attempts=1))
    r = run.records[0]
    assert r.executed and not r.success and r.reason == "no_seal"
    assert r.tries == 3 and r.metrics["align"]["tries"] == 3 and r.metrics["align"]["aligning_iterations"] <= 30
    assert _status(cell) == {1: "in_bin"} and run.stop_reason == "attempt_limit"


def test_upside_down_part_is_reported_and_left():
    cell = _flat_cell([(0.45, 0.0)], flipped=(1,))
    run = run_pipeline(cell, _pipeline(cell, TruthPerception(cell), max_attempts=3))
    first = run.records[0]
    assert not first.executed and first.reason.startswith("upside_down") and "remove it by hand" in first.reason
    assert len(run.records) == 1  # not selected again: the loop ends
    assert _status(cell) == {1: "in_bin"}


def test_occlusion_answer_drops_the_detection_underneath():
    cell = _flat_cell([(0.40, 0.0), (0.49, 0.0)])  # close: centre distance < 1.4 mean box width
    eyes = TruthPerception(cell)
    asked = []

    def b_on_a(frame, a, b):
        asked.append((eyes.part_of(frame, a), eyes.part_of(frame, b)))
        return "right"

    pipeline = _pipeline(cell, eyes, occlusion=b_on_a)
    ctx = StageContext(cell, AvoidList(pipeline.loop.avoid))
    ctx.sensing(True)
    found = list(pipeline.sense.sense(ctx).candidates)
    assert asked == [(1, 2)]
    assert ctx.cycle_metrics["pose_detections"] == {"views": 1, "detections": 2, "occluded": 1}
    assert len(found) == 1 and np.linalg.norm(found[0].point_base_m[:2] - [0.49, 0.0]) < 0.01  # part 1 dropped
