"""`binpick photos`: the folders a user would shoot, shot in the cell."""

import json

import cv2
import numpy as np

from binpick.cell.sim.photo_config import PhotoSessionConfig
from binpick.cell.sim.photo_session import shoot_photos


def test_photo_session_writes_backgrounds_parts_and_board_views(tmp_path):
    m = shoot_photos(tmp_path, PhotoSessionConfig(lights=("strong", "weak"), parts=("cube",), board_views=3,
                                                  part_poses=2))
    # 3 cameras × 2 lights; parts: × 2 poses (flat, then dropped)
    assert len(m["files"]["backgrounds"]) == 2 * 3 and len(m["files"]["parts"]) == 2 * 3 * 2
    assert (tmp_path / "parts/cube/pose1/overhead_weak.png").is_file()
    for f in m["files"]["backgrounds"] + m["files"]["parts"] + m["files"]["calibration"]:
        assert (tmp_path / f).is_file()
    bg = cv2.imread(str(tmp_path / "backgrounds/overhead/strong.png"))
    part = cv2.imread(str(tmp_path / "parts/cube/overhead_strong.png"))
    diff = np.abs(bg.astype(int) - part.astype(int)).max(axis=2) > 30
    ys, xs = np.nonzero(diff)
    assert diff.sum() > 100 and abs(xs.mean() - 319.5) < 20 and abs(ys.mean() - 239.5) < 20  # the part, centred
    weak = cv2.imread(str(tmp_path / "backgrounds/overhead/weak.png"))
    assert weak.mean() < bg.mean()
    poses = json.loads((tmp_path / "calibration/wrist/tool_poses.json").read_text())["T_base_tool"]
    assert len(poses) == 3
    for i in range(3):
        for cam in ("wrist_left", "wrist_right"):
            g = cv2.imread(str(tmp_path / f"calibration/wrist/view_{i:02d}_{cam}.png"), cv2.IMREAD_GRAYSCALE)
            assert cv2.findChessboardCornersSB(g, (9, 6))[0]
    truth = json.loads((tmp_path / "sim_truth.json").read_text())
    assert abs(truth["stereo_baseline_m"] - 0.15) < 1e-6
    assert m["plane_distance_m"]["overhead"] == 1.0


def test_photo_session_rejects_an_unknown_light():
    import pytest

    from binpick.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="strong"):
        PhotoSessionConfig(lights=("sunset",))
