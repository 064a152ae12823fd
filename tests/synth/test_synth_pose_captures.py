"""Seed 001 data gathering in the cell: pose labels against truth, re-rendered augmentation, resume,
determinism, occlusion labels against visibility, detector samples."""

import json

import cv2
import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.staging import pose_part, teleport_tool
from binpick.errors import ConfigError, DatasetError
from binpick.geometry.transforms import invert_T, rotation_about_axis
from binpick.perception.pose_estimate import crop_box_patch, square_box
from binpick.perception.pose_labels import part_normal_in_camera, position_coefficients
from binpick.synth.pose_augment import (
    SYMMETRIES,
    PatchSymmetry,
    apply_to_patch,
    symmetry_matrix,
    transform_normal,
    transform_position,
)
from binpick.synth.pose_captures import (
    CAMERA,
    PoseCaptureConfig,
    camera_pose_for_pixel,
    capture_pose_dataset,
    mask_box,
    pose_cell_config,
    resting_pose,
    view_rotation,
)
from binpick.synth.scan_captures import (
    DetectorCaptureConfig,
    OcclusionCaptureConfig,
    capture_detector_samples,
    capture_occlusion_dataset,
    load_detector_samples,
    occlusion_label,
)
from binpick.training.data import read_index

CFG = PoseCaptureConfig(n_samples=6, views_per_placement=3, save_frames=True, lights=("strong", "mixed"), seed=5,
                        neighbours=(2, 3))


def _rgb(path):
    return cv2.imread(str(path), cv2.IMREAD_COLOR)[..., ::-1]


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    return capture_pose_dataset(tmp_path_factory.mktemp("pose") / "d", CFG)


def test_pose_labels_match_the_truth_recomputed_independently(captured):
    index = read_index(captured)
    assert index.manifest["complete"] and index.manifest["kind"] == "pose" and len(index.labels) == 6
    for lb in index.labels:
        T_bc, T_bp = np.asarray(lb["T_base_camera"]), np.asarray(lb["T_base_part"])
        R = T_bc[:3, :3].T @ T_bp[:3, :3]
        np.testing.assert_allclose(lb["normal"], R[:, 2], atol=1e-7)  # eq 4.6: the part's z in the camera
        top = np.array([0.0, 0.0, 0.02])  # the octagonal prism is 40 mm tall: its top face centre
        p = R @ top + T_bc[:3, :3].T @ (T_bp[:3, 3] - T_bc[:3, 3])
        np.testing.assert_allclose(lb["p_camera_m"], p, atol=1e-7)
        d = lb["intrinsics"]
        K = np.array([[d["fx"], 0, d["cx"]], [0, d["fy"], d["cy"]], [0, 0, 1.0]])
        (u, v), = cv2.projectPoints(p[None], np.zeros(3), np.zeros(3), K, np.asarray(d["dist"]))[0][:, 0]
        x, y, w, h = lb["box_px"]
        assert w == h and float(x).is_integer() and float(y).is_integer()
        np.testing.assert_allclose(lb["position"], [p[2] * w, u - (x - 0.5), (y + h - 0.5) - v], atol=1e-5)
        assert 0.25 <= p[2] <= 0.6 and lb["view_tilt_deg"] <= 45 + 1e-6 and lb["incline_deg"] <= 29
        # the image agrees: the origin's pixel shows the (green) part, the patch is the frame's box crop
        frame = _rgb(captured / lb["frame"])
        r, g, b = frame[round(v), round(u)].astype(int)
        assert g > r + 40 and g > b + 40, (u, v)
        patch, used = crop_box_patch(frame, lb["box_px"], 64)
        np.testing.assert_array_equal(used, lb["box_px"])
        np.testing.assert_array_equal(patch, _rgb(captured / lb["file"]))


def test_neighbours_lie_around_the_part_and_never_hide_it(captured):
    index = read_index(captured)
    for lb in index.labels:
        frame = _rgb(captured / lb["frame"])
        r, g, b = (frame[..., k].astype(int) for k in range(3))
        n, _, stats, _ = cv2.connectedComponentsWithStats(((g > r + 40) & (g > b + 40)).astype(np.uint8))
        assert sum(stats[1:, cv2.CC_STAT_AREA] > 300) >= 2, "the part and at least one neighbour in view"
        assert lb["visible_px"] > 0


def test_same_seed_same_bytes_resume_and_other_config_refused(captured, tmp_path):
    again = capture_pose_dataset(tmp_path / "d", CFG)
    for name in ("images/000004.png", "frames/000004.png", "labels.jsonl"):
        assert (again / name).read_bytes() == (captured / name).read_bytes()
    # an interrupted run: sample 4 lost its label (its resume marker); only it is captured again
    (again / "labels" / "000004.json").unlink()
    (again / "images" / "000004.png").unlink()
    before = (again / "images" / "000001.png").stat().st_mtime_ns
    capture_pose_dataset(again, CFG)
    assert (again / "images" / "000001.png").stat().st_mtime_ns == before
    assert (again / "images" / "000004.png").read_bytes() == (captured / "images" / "000004.png").read_bytes()
    assert (again / "labels.jsonl").read_bytes() == (captured / "labels.jsonl").read_bytes()
    with pytest.raises(DatasetError, match="another configuration"):
        capture_pose_dataset(again, PoseCaptureConfig(n_samples=6, seed=6))


def test_capture_config_errors_name_the_fix():
    with pytest.raises(ConfigError, match="detector"):
        PoseCaptureConfig(box_source="hog")
    with pytest.raises(ConfigError, match="light preset"):
        PoseCaptureConfig(lights=("dim",))


def test_rolling_the_camera_re_renders_the_rotated_patch_and_label():
    """The 8-fold augmentation's rotation rule against the simulator: roll the camera 90° about its optical
    axis (the part's top centre on the principal point), re-render, and compare with the transformed sample."""
    cell = SimCell(pose_cell_config(SimCellConfig(), n_parts=1))
    geo = cell.part_types[cell.part_kind[1]]
    b = cell.config.bin
    T_part = resting_pose(geo.visual_vertices, rotation_about_axis(np.array([0.6, 0.8, 0.0]), np.radians(20))
                          @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), 0.3), b.center_xy_m, b.floor_thickness_m)
    pose_part(cell, 1, T_part)
    intr = cell.setups[CAMERA].intrinsics
    top = T_part[:3, :3] @ [0, 0, 0.02] + T_part[:3, 3]
    R0 = view_rotation(T_part[:3, 2], np.radians(25), 1.0, 0.4)
    T_tc = cell.T_tool_camera(CAMERA)

    def shoot(roll_rad, box=None):
        R = R0 @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), roll_rad)
        T_cam = camera_pose_for_pixel(R, top, np.array([intr.cx, intr.cy]), 0.55, intr)  # below the cup in view
        assert teleport_tool(cell, T_cam @ invert_T(T_tc), tol_m=1e-5, tol_rad=1e-5) is not None
        frame = cell.capture(CAMERA)
        if box is None:
            box = square_box(mask_box(cell.render_truth(CAMERA)["instances"] == 1))
        patch, box = crop_box_patch(frame.rgb, box, 64)
        p = invert_T(frame.T_base_camera) @ np.r_[top, 1.0]
        return patch, part_normal_in_camera(frame.T_base_camera, T_part), position_coefficients(p[:3], intr, box), box

    patch0, n0, c0, box0 = shoot(0.0)
    centre0 = box0[:2] - 0.5 + box0[2:] / 2 - [intr.cx, intr.cy]
    for quarter in (1, 2, 3):
        # R0·Rz(q·90°): a fixed point's camera coordinates turn by Rz(-q·90°), (X, Y) → (Y, -X) for q = 1,
        # which is PatchSymmetry(q) (pose_augment); the box turns with the image about the principal point
        g = PatchSymmetry(quarter, False)
        centre = symmetry_matrix(g) @ centre0 + [intr.cx, intr.cy]
        patch, n, c, _ = shoot(quarter * np.pi / 2, np.r_[centre + 0.5 - box0[2:] / 2, box0[2:]])
        diffs = {h: np.abs(apply_to_patch(h, patch0).astype(int) - patch).mean() for h in SYMMETRIES}
        assert min(diffs, key=diffs.get) == g and diffs[g] < 3.0, diffs
        assert sorted(diffs.values())[1] > 3 * diffs[g]
        np.testing.assert_allclose(transform_normal(g, n0), n, atol=1e-4)
        np.testing.assert_allclose(transform_position(g, c0, box0[2]), c, atol=0.05)


def test_occlusion_label_rule():
    occ = {1: (2,), 2: (), 3: (4,), 4: (3,)}
    assert occlusion_label(1, 2, occ) == "right" and occlusion_label(2, 1, occ) == "left"
    assert occlusion_label(2, 5, occ) == "same" and occlusion_label(3, 4, occ) is None


def test_occlusion_labels_agree_with_the_cells_visibility(tmp_path):
    cfg = OcclusionCaptureConfig(n_scenes=1, n_parts=(22, 22), lights=("strong",), seed=2)
    out = capture_occlusion_dataset(tmp_path / "occ", cfg)
    index = read_index(out)
    assert index.manifest["kind"] == "occlusion" and len(index.labels) >= 3
    scene = json.loads((out / "scenes" / "000000.json").read_text())
    cell = SimCell(pose_cell_config(SimCellConfig(), n_parts=22))
    cell.reset(scene["seed"])
    T_bc = np.asarray(scene["T_base_camera"])
    assert teleport_tool(cell, T_bc @ invert_T(cell.T_tool_camera(CAMERA))) is not None
    vis, _ = cell.visibility(CAMERA)
    for lb in index.labels:
        a, b = lb["part_a"], lb["part_b"]
        want = "right" if b in vis[a].occluded_by else "left" if a in vis[b].occluded_by else "same"
        assert lb["occlusion"] == want and lb["class"] == ["left", "right", "same"].index(want)
        img = cv2.imread(str(out / lb["file"]))
        assert img.shape == (32, 32, 3)
    assert {lb["occlusion"] for lb in index.labels} - {"same"}, "a 22-part bin has overlapping pairs"


def test_detector_samples_positives_and_part_free_negatives(tmp_path):
    out = capture_detector_samples(tmp_path / "hog", DetectorCaptureConfig(n_scenes=1, n_parts=(6, 6), seed=1))
    samples = load_detector_samples(out)
    pos, neg, frames, boxes = samples.positives, samples.negatives, samples.frames, samples.boxes
    assert pos and all(p.shape == (64, 64, 3) for p in pos)
    assert len(neg) == len(frames) == 1 and neg[0].shape == frames[0].shape == (480, 640, 3)
    assert boxes[0].shape[1] == 4 and len(boxes[0]) >= len(pos)
    assert len(samples.part_boxes[0]) >= len(boxes[0])  # every visible part, partly hidden ones too
    assert samples.scenes[0][0] is frames[0]

    def green(img):
        r, g, b = (img[..., k].astype(int) for k in range(3))
        return int(np.sum((g > r + 40) & (g > b + 40)))

    assert green(frames[0]) > 2000 and green(neg[0]) == 0  # the parts are taken out, nothing else changes
    assert all(green(p) > 0.3 * 64 * 64 for p in pos)
