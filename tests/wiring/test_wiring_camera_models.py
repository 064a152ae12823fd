"""The simulated cell calibrated as a user calibrates a real one, and the models it then reports.

One calibration session (15 board photos per camera, about half a minute) is shared by the file. Bounds:
the overhead camera's pose from eye-to-hand within 2 mm and 0.2° of the simulator's truth, focal lengths
within 0.5 %, the wrist cameras' hand-eye within 2 mm.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from binpick.cell.cell_file import load_cell_file
from binpick.cell.conformance.runner import assert_conforms
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.geometry.transforms import rotation_angle_between
from binpick.wiring.camera_models import CameraModelsConfig, calibrate_sim_cameras, with_camera_models

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    root = tmp_path_factory.mktemp("cache")
    t0 = time.perf_counter()
    cfg = with_camera_models(SimCellConfig(n_parts=0), CameraModelsConfig(), root=root)
    print(f"calibration session: {time.perf_counter() - t0:.1f} s")
    return cfg, root


def _errors(truth_cell: SimCell, cell: SimCell) -> dict[str, tuple[float, float, float]]:
    out = {}
    for a, b in zip(truth_cell.describe().cameras, cell.describe().cameras, strict=True):
        assert a.name == b.name and a.mount == b.mount
        out[a.name] = (abs(b.intrinsics.fx / a.intrinsics.fx - 1),
                       1e3 * float(np.linalg.norm(a.T_mount_camera[:3, 3] - b.T_mount_camera[:3, 3])),
                       float(np.degrees(rotation_angle_between(a.T_mount_camera[:3, :3], b.T_mount_camera[:3, :3]))))
    return out


def test_calibrated_models_are_near_the_truth(calibrated):
    cfg, _ = calibrated
    cell, truth = SimCell(cfg), SimCell(dataclasses.replace(cfg, calibration=None))
    errors = _errors(truth, cell)
    print({k: f"fx {100 * e[0]:.3f} %, {e[1]:.2f} mm, {e[2]:.3f} deg" for k, e in errors.items()})
    f_err, t_mm, r_deg = errors["overhead"]
    assert t_mm < 2.0 and r_deg < 0.2  # eye-to-hand
    assert f_err < 0.005
    for name in ("wrist_left", "wrist_right", "wrist_center"):
        assert errors[name][0] < 0.005 and errors[name][1] < 2.0
    assert all(e[1] > 0 for e in errors.values())  # measured, not copied from the simulator


def test_frames_carry_the_calibrated_models(calibrated):
    cfg, _ = calibrated
    cell = SimCell(cfg)
    model = cell.describe().camera("overhead")
    frame = cell.capture("overhead")
    assert frame.intrinsics == model.intrinsics
    assert np.array_equal(frame.T_base_camera, model.T_mount_camera)
    wrist = cell.capture("wrist_left")
    T_expected = cell.tool_pose() @ cell.describe().camera("wrist_left").T_mount_camera
    assert np.allclose(wrist.T_base_camera, T_expected)
    truth = SimCell(dataclasses.replace(cfg, calibration=None)).capture("overhead")
    assert frame.intrinsics != truth.intrinsics and np.array_equal(frame.rgb.shape, truth.rgb.shape)


def test_the_calibrated_cell_conforms(calibrated):
    cfg, _ = calibrated
    assert_conforms(SimCell(dataclasses.replace(cfg, n_parts=1)))


def test_the_calibration_is_cached_and_written_as_a_cell_file(calibrated):
    cfg, root = calibrated
    t0 = time.perf_counter()
    again = calibrate_sim_cameras(SimCellConfig(parts=("cube",), n_parts=5, light="weak", seed=9), root=root)
    assert time.perf_counter() - t0 < 10  # lights, parts and seed do not change the cameras
    assert str(again) == cfg.calibration
    cf = load_cell_file(again)
    assert {c.name for c in cf.cameras} == {"overhead", "wrist_left", "wrist_right", "wrist_center"}
    assert cf.camera("overhead").mount == "fixed" and cf.camera("wrist_left").mount == "tool"
    assert all(c.intrinsics.is_file() and c.pose.is_file() for c in cf.cameras)
    assert (again.parent / "report.json").is_file()


def test_truth_keeps_the_simulators_models(calibrated):
    cfg, _ = calibrated
    assert with_camera_models(cfg, CameraModelsConfig(models="truth")).calibration is None
    assert with_camera_models(cfg).calibration == cfg.calibration  # an explicit calibration is kept
    with pytest.raises(Exception, match="cameras.models.*calibrated, truth"):
        CameraModelsConfig(models="guess")  # type: ignore[arg-type]


def test_a_given_cell_file_is_reported_without_calibrating(calibrated, tmp_path):
    cfg, _ = calibrated
    given = with_camera_models(SimCellConfig(n_parts=0), CameraModelsConfig(cell_file=cfg.calibration),
                               root=tmp_path / "empty-cache")
    assert given.calibration == cfg.calibration and not (tmp_path / "empty-cache").exists()
    from binpick.errors import ConfigError

    with pytest.raises(ConfigError, match="does not exist"):
        with_camera_models(SimCellConfig(n_parts=0), CameraModelsConfig(cell_file=str(tmp_path / "nope.yaml")))
