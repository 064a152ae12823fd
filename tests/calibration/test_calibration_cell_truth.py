"""In the MuJoCo cell, every calibration recovers the cell's truth (issue 3).

The real pipeline: the photo session's board views (board moved in front of
the fixed overhead camera; tool moved over the board on the bin floor for the
wrist cameras), written as PNGs, then ``calibrate_camera`` (k3 held at 0, as
``binpick calibrate`` does for the wrist cameras), ``calibrate_stereo`` and
``calibrate_hand_eye`` (Park) on those files. Bounds from the issue: focal
length within 0.5 %, k1 within 0.02, stereo baseline within 1 mm, hand-eye
translation within 2 mm.
"""

from __future__ import annotations

import dataclasses
import json
import time

import cv2
import numpy as np
import pytest

from binpick.calibration import calibrate_camera, calibrate_hand_eye, calibrate_stereo

pytest.importorskip("mujoco")

BOARD = (9, 6)
SQUARE_M = 0.025
VIEWS = 12  # per rig (overhead; wrist trio); the shipped session shoots 24–30
WRIST = ("wrist_left", "wrist_right", "wrist_center")


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.cell.sim.board_photos import calibration_truth, cell_board, shoot_overhead_board, shoot_wrist_board
    from binpick.cell.sim.photo_config import PhotoSessionConfig

    board = cell_board()
    assert (board.cols, board.rows, board.square_m) == (*BOARD, SQUARE_M)
    out = tmp_path_factory.mktemp("cell_board_views")
    cfg = PhotoSessionConfig(board_views=VIEWS, seed=0)
    t0 = time.perf_counter()
    cell = SimCell(dataclasses.replace(SimCellConfig(), n_parts=0, light="strong", seed=0))
    try:
        shoot_overhead_board(cell, out, cfg)
        shoot_wrist_board(cell, out, cfg)
        truth = calibration_truth(cell)
    finally:
        cell.rig.close()
    print(f"shot {VIEWS}+{VIEWS} board views in {time.perf_counter() - t0:.1f} s")
    return out, truth


def _focal_error(cal, truth, cam):
    K = np.asarray(truth["cameras"][cam]["K"])
    return max(abs(cal.intrinsics.fx / K[0, 0] - 1), abs(cal.intrinsics.fy / K[1, 1] - 1))


def test_cell_calibrations_recover_the_truth(session):
    out, truth = session
    wrist_dir = out / "calibration" / "wrist"
    overhead = sorted((out / "calibration" / "overhead").glob("view_*.png"))
    files = {cam: sorted(wrist_dir.glob(f"view_*_{cam}.png")) for cam in WRIST}
    poses = [np.asarray(T) for T in json.loads((wrist_dir / "tool_poses.json").read_text())["T_base_tool"]]
    assert len(overhead) == VIEWS and len(poses) == VIEWS
    assert all(len(f) == VIEWS for f in files.values())

    cals = {"overhead": calibrate_camera(overhead, BOARD, SQUARE_M, flags=cv2.CALIB_FIX_K3)}
    for cam in WRIST:
        cals[cam] = calibrate_camera(files[cam], BOARD, SQUARE_M, flags=cv2.CALIB_FIX_K3)
    hand_eye = {cam: calibrate_hand_eye(poses, files[cam], BOARD, SQUARE_M, cals[cam], method="park")
                for cam in WRIST}
    stereo = calibrate_stereo(files["wrist_left"], files["wrist_right"], BOARD, SQUARE_M,
                              cals["wrist_left"], cals["wrist_right"])

    failures = []
    for cam, cal in cals.items():
        focal = _focal_error(cal, truth, cam)
        k1, k1_true = cal.intrinsics.dist[0], truth["cameras"][cam]["dist"][0]
        line = (f"{cam}: {cal.views_used} views, rms {cal.rms_px:.3f} px, focal error {100 * focal:.3f} %, "
                f"k1 {k1:+.4f} (true {k1_true:+.4f})")
        if cam in hand_eye:
            t_true = np.asarray(truth["T_tool_camera"][cam])[:3, 3]
            he_mm = 1e3 * float(np.linalg.norm(hand_eye[cam].T[:3, 3] - t_true))
            line += f", hand-eye translation error {he_mm:.2f} mm"
            if he_mm >= 2.0:
                failures.append(f"{cam} hand-eye {he_mm:.2f} mm")
        print(line)
        assert cal.views_used == VIEWS, f"{cam}: {cal.skipped}"
        if focal >= 0.005:
            failures.append(f"{cam} focal {100 * focal:.3f} %")
        if abs(k1 - k1_true) >= 0.02:
            failures.append(f"{cam} k1 {k1:+.4f} vs {k1_true:+.4f}")
    base_err_mm = 1e3 * abs(stereo.baseline_m - truth["stereo_baseline_m"])
    print(f"stereo baseline {1e3 * stereo.baseline_m:.2f} mm (true {1e3 * truth['stereo_baseline_m']:.2f} mm), "
          f"rms {stereo.rms_px:.3f} px over {len(stereo.used)} pairs")
    if base_err_mm >= 1.0:
        failures.append(f"baseline off by {base_err_mm:.2f} mm")
    assert not failures, "; ".join(failures)
