"""Ground truth lines up with the images: masks, depth, projections, in every camera."""

import numpy as np
import pytest
import trimesh

from binpick.geometry.camera import backproject, project_points
from tests.cell.sim.conftest import look_with
from binpick.geometry.transforms import invert_T, transform_points


def _world_mesh(cell, pid):
    state = next(s for s in cell.part_states() if s.id == pid)
    geo = cell.part_types[cell.part_kind[pid]]
    return trimesh.Trimesh(transform_points(state.T_world_part, geo.visual_vertices), geo.visual_faces), state


@pytest.mark.parametrize("camera", ["overhead", "wrist_left", "wrist_right", "wrist_center"])
def test_projected_centre_lies_in_its_instance_mask(box_cell, camera):
    look_with(box_cell, camera)
    vis, instances = box_cell.visibility(camera)
    frame = box_cell.capture(camera)
    checked = 0
    for s in box_cell.part_states():
        v = vis.get(s.id)
        if s.status != "in_bin" or v is None or v.visible_fraction < 0.98 or v.visible_px < 200:
            continue  # partly hidden parts may have their centre covered
        uv = project_points(transform_points(invert_T(frame.T_base_camera), s.T_world_part[:3, 3][None]), frame.intrinsics)[0]
        u, v_ = np.round(uv).astype(int)
        assert 0 <= u < instances.shape[1] and 0 <= v_ < instances.shape[0]
        assert instances[v_, u] == s.id, f"part {s.id} centre at {uv} not in its mask ({camera})"
        checked += 1
    assert checked >= 1, f"no unoccluded part seen by {camera}"


@pytest.mark.parametrize("camera", ["overhead", "wrist_left", "wrist_center"])
def test_depth_at_mask_centroid_backprojects_onto_the_part(box_cell, camera):
    look_with(box_cell, camera)
    truth = box_cell.render_truth(camera)
    frame = box_cell.capture(camera)
    errors = []
    for pid in np.unique(truth["instances"]):
        if pid == 0:
            continue
        ys, xs = np.nonzero(truth["instances"] == pid)
        if len(xs) < 300:
            continue
        u, v = int(round(xs.mean())), int(round(ys.mean()))
        if truth["instances"][v, u] != pid:
            continue
        p_cam = backproject(np.array([[u, v]], float), np.array([truth["depth_m"][v, u]]), frame.intrinsics)
        p_world = transform_points(frame.T_base_camera, p_cam)
        mesh, _ = _world_mesh(box_cell, int(pid))
        _, dist, _ = trimesh.proximity.closest_point(mesh, p_world)
        errors.append(float(dist[0]))
    assert errors, "no part large enough in view"
    assert max(errors) <= 0.002, f"{camera}: back-projection errors {np.round(np.array(errors) * 1e3, 2)} mm"


def test_rgb_depth_and_instances_share_the_image_geometry(box_cell):
    look_with(box_cell, "overhead")
    truth = box_cell.render_truth("overhead")
    frame = box_cell.capture("overhead")
    assert frame.rgb.shape[:2] == truth["depth_m"].shape == truth["instances"].shape == (480, 640)
    assert truth["instances"].dtype == np.uint16 and truth["depth_m"].dtype == np.float32
    assert frame.depth_m is not None and frame.intrinsics.dist[0] != 0.0
    floor = truth["depth_m"][truth["instances"] == 0]
    assert 0.8 < np.median(floor) < 1.1  # the bin floor is ~1 m below the overhead camera


def test_scene_truth_reports_occlusion_from_above(box_cell):
    look_with(box_cell, "overhead")
    vis, _ = box_cell.visibility("overhead")
    for pid, v in vis.items():
        assert 0.0 <= v.visible_fraction <= 1.0
        assert pid not in v.occluded_by
        if not v.occluded_by:
            assert v.visible_fraction > 0.9
