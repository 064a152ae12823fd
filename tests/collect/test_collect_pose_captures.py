"""Seed 001's pose dataset through the collection protocols: labels against truth, neighbours, determinism,
resume, refusals."""

import cv2
import numpy as np
import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.collect.pose_captures import PoseCaptureConfig, capture_pose_dataset
from binpick.collect.workcell import Workcell
from binpick.errors import ConfigError, DatasetError, UnknownNameError
from binpick.perception.pose_estimate import crop_box_patch
from binpick.training.data import read_index
from binpick.wiring.sim import pose_cell_config, sim_workcell

CFG = PoseCaptureConfig(n_samples=4, views_per_placement=2, save_frames=True, lights=("strong", "mixed"), seed=5,
                        neighbours=(2, 3))


def _rgb(path):
    return cv2.imread(str(path), cv2.IMREAD_COLOR)[..., ::-1]


@pytest.fixture(scope="module")
def workcell():
    return sim_workcell(pose_cell_config(SimCellConfig(), n_parts=1 + CFG.neighbours[1]))


@pytest.fixture(scope="module")
def captured(tmp_path_factory, workcell):
    return capture_pose_dataset(tmp_path_factory.mktemp("pose") / "d", workcell, CFG)


def test_pose_labels_match_the_truth_recomputed_independently(captured):
    index = read_index(captured)
    m = index.manifest
    assert m["complete"] and m["kind"] == "pose" and len(index.labels) == 4 and m["part"] == "octagonal_prism"
    assert m["grasp_point_part_m"] == pytest.approx([0.0, 0.0, 0.02])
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
    for lb in read_index(captured).labels:
        frame = _rgb(captured / lb["frame"])
        r, g, b = (frame[..., k].astype(int) for k in range(3))
        n, _, stats, _ = cv2.connectedComponentsWithStats(((g > r + 40) & (g > b + 40)).astype(np.uint8))
        assert sum(stats[1:, cv2.CC_STAT_AREA] > 300) >= 2, "the part and at least one neighbour in view"
        assert lb["visible_px"] > 0


def test_same_seed_same_bytes_whatever_the_cell_did_before_and_resume(captured, workcell, tmp_path):
    workcell.stager.new_bin(123, 2, "weak")  # another scene in between: the captures do not depend on it
    again = capture_pose_dataset(tmp_path / "d", workcell, CFG)
    for name in ("images/000003.png", "frames/000003.png", "labels.jsonl", "manifest.json"):
        assert (again / name).read_bytes() == (captured / name).read_bytes()
    # an interrupted run: sample 3 lost its label (its resume marker); only it is captured again
    (again / "labels" / "000003.json").unlink()
    (again / "images" / "000003.png").unlink()
    before = (again / "images" / "000001.png").stat().st_mtime_ns
    capture_pose_dataset(again, workcell, CFG)
    assert (again / "images" / "000001.png").stat().st_mtime_ns == before
    assert (again / "images" / "000003.png").read_bytes() == (captured / "images" / "000003.png").read_bytes()
    assert (again / "labels.jsonl").read_bytes() == (captured / "labels.jsonl").read_bytes()
    with pytest.raises(DatasetError, match="another configuration"):
        capture_pose_dataset(again, workcell, PoseCaptureConfig(n_samples=4, seed=6))


def test_refusals_name_the_fix(workcell, tmp_path):
    with pytest.raises(ConfigError, match="simulated cell"):
        capture_pose_dataset(tmp_path / "x", Workcell(workcell.cell), CFG)  # a real cell: no stager
    with pytest.raises(UnknownNameError, match="light preset"):
        capture_pose_dataset(tmp_path / "y", workcell, PoseCaptureConfig(n_samples=1, lights=("dim",)))
    mixed = sim_workcell(SimCellConfig(parts=("cube", "octagonal_prism"), n_parts=2))
    with pytest.raises(ConfigError, match="one part type"):
        capture_pose_dataset(tmp_path / "z", mixed, PoseCaptureConfig(n_samples=1, neighbours=(0, 1)))
