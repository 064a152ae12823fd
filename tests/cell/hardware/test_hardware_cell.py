"""The hardware cell passes the shared conformance checklist as far as it can here: cameras from files (frame
folders, a video file through OpenCV) and a UR arm on the dry-run transport, with motion; cameras only,
without. The RealSense and ur_rtde drivers need their hardware: here only their conversions and the missing
extra's error are checked."""

import numpy as np
import pytest
import yaml

from binpick.cell.cell_file import load_cell_file
from binpick.cell.conformance.runner import assert_conforms, check_names
from binpick.cell.hardware.opencv_camera import OpenCVCamera
from binpick.cell.hardware.realsense_camera import RealSenseCamera, depth_m_from_z16, intrinsics_from_realsense
from binpick.cell.interface import Cell
from binpick.errors import CalibrationError, CellError, ConfigError, UnknownNameError
from binpick.wiring.hardware import hardware_cell, is_hardware

from .conftest import H, W, seal_on_floor, write_hardware_files

NO_MOTION = ("protocol", "camera_names", "describe", "describe.cameras", "describe.regions", "capture[overhead]",
             "capture.unknown_camera", "time.wait", "suction.off_idempotent", "suction.jaw_calls_refused")


def test_hardware_cell_with_a_dry_run_ur_conforms(hardware_files):
    cf = load_cell_file(hardware_files)
    assert is_hardware(cf)
    cell = hardware_cell(cf, dry_run=True, digital_in=seal_on_floor)
    try:
        assert isinstance(cell, Cell)
        report = assert_conforms(cell, floor_seals=True)
        assert len(report.results) == len(check_names(cell))
        assert {"capture[overhead]", "capture[wrist]", "suction.guarded_floor_seal"} <= {r.name for r in report.results}
        sent = [c.name for c in cell._robot._x.sent]  # what would have gone to the controller
        assert {"moveL", "moveJ", "stopL", "setDigitalOut"} <= set(sent)
    finally:
        cell.close()


def test_hardware_cell_without_a_seal_on_the_floor_conforms(hardware_files):
    cell = hardware_cell(load_cell_file(hardware_files), dry_run=True)
    try:
        assert_conforms(cell)
    finally:
        cell.close()


def test_cameras_only_cell_conforms_without_motion(tmp_path):
    cell = hardware_cell(load_cell_file(write_hardware_files(tmp_path, robot="none")))
    assert_conforms(cell, allow_motion=False, only=NO_MOTION)
    with pytest.raises(CellError, match="no robot"):
        cell.move_tool(np.eye(4))
    with pytest.raises(CellError, match="no robot"):
        cell.set_suction(True)
    cell.close()


def test_a_tool_camera_is_posed_by_the_measured_flange(hardware_files):
    cell = hardware_cell(load_cell_file(hardware_files), dry_run=True)
    T = cell.tool_pose()
    T[:3, 3] += [0.05, -0.02, -0.1]
    cell.move_tool(T)
    f = cell.capture("wrist")
    np.testing.assert_allclose(f.T_base_camera, cell.tool_pose() @ cell.describe().camera("wrist").T_mount_camera,
                               atol=1e-9)
    assert f.depth_m is None and f.rgb.shape == (H, W, 3)
    cell.close()


def test_opencv_camera_replays_a_video_and_checks_its_size(hardware_files):
    video = str(hardware_files.parent / "wrist.avi")
    cam = OpenCVCamera(video)
    means = [float(cam.grab().rgb.mean()) for _ in range(6)]
    assert means[0] < means[1] < means[2] < means[3] and abs(means[4] - means[0]) < 3  # it starts again
    cam.close()
    cam = OpenCVCamera(video, width_px=W * 2, height_px=H * 2)
    with pytest.raises(CellError, match=f"delivers {W}x{H} images"):
        cam.grab()
    cam.close()
    with pytest.raises(ConfigError, match="OpenCV cannot open camera"):
        OpenCVCamera(str(hardware_files.parent / "missing.avi"))


def test_realsense_conversions_and_the_missing_extra():
    d = depth_m_from_z16(np.array([[0, 1000], [65535, 250]], np.uint16), 0.001)
    assert d.dtype == np.float32
    np.testing.assert_allclose(d, [[0.0, 1.0], [65.535, 0.25]], rtol=1e-6)
    with pytest.raises(ValueError, match="uint16"):
        depth_m_from_z16(np.zeros((2, 2), np.float32), 0.001)

    class Intr:  # what pyrealsense2.intrinsics carries
        width, height, fx, fy, ppx, ppy, coeffs = 640, 480, 615.2, 615.9, 321.4, 242.7, [0.1, -0.2, 0.001, 0.0, 0.05]

    i = intrinsics_from_realsense(Intr())
    assert (i.width, i.height, i.fx, i.cy) == (640, 480, 615.2, 242.7) and i.dist == (0.1, -0.2, 0.001, 0.0, 0.05)
    try:
        import pyrealsense2  # noqa: F401
    except ImportError:
        with pytest.raises(ConfigError, match=r"pip install 'binpick\[realsense\]'"):
            RealSenseCamera()
    else:
        pytest.skip("pyrealsense2 is installed; starting it needs a camera")


def edit(path, change):
    doc = yaml.safe_load(path.read_text())
    change(doc)
    path.write_text(yaml.safe_dump(doc))
    return load_cell_file(path)


def test_bad_hardware_files_get_errors_that_name_the_fix(hardware_files):
    with pytest.raises(ConfigError, match="needs the bin and tray sections"):
        hardware_cell(edit(hardware_files, lambda d: d.pop("bin")), dry_run=True)
    hardware_files = write_hardware_files(hardware_files.parent)
    with pytest.raises(ConfigError, match="has no pose file"):
        hardware_cell(edit(hardware_files, lambda d: d["cameras"]["wrist"].pop("pose")), dry_run=True)
    hardware_files = write_hardware_files(hardware_files.parent)
    with pytest.raises(UnknownNameError, match="valid driver of camera overheads: folder, opencv, realsense"):
        hardware_cell(edit(hardware_files, lambda d: d["cameras"]["overhead"].update(driver="kinect")), dry_run=True)
    hardware_files = write_hardware_files(hardware_files.parent)
    with pytest.raises(UnknownNameError, match="unknown key of robot"):
        hardware_cell(edit(hardware_files, lambda d: d["robot"].update(speed=1)), dry_run=True)
    hardware_files = write_hardware_files(hardware_files.parent)
    with pytest.raises(UnknownNameError, match="valid robot driver"):
        hardware_cell(edit(hardware_files, lambda d: d["robot"].update(driver="kuka")), dry_run=True)
    hardware_files = write_hardware_files(hardware_files.parent)
    with pytest.raises(ConfigError, match="rim_z_m above floor_z_m"):
        edit(hardware_files, lambda d: d["bin"].update(rim_z_m=0.0))
    hardware_files = write_hardware_files(hardware_files.parent)
    (hardware_files.parent / "wrist.pose.yaml").write_text("not a pose")
    with pytest.raises(CalibrationError):
        hardware_cell(load_cell_file(hardware_files), dry_run=True)


def test_a_camera_calibrated_at_another_size_is_refused_at_capture(hardware_files):
    from binpick.cell.camera_files import write_intrinsics
    from binpick.geometry.camera import CameraIntrinsics

    write_intrinsics(hardware_files.parent / "overhead.yaml", CameraIntrinsics(320, 240, 300, 300, 160, 120))
    cell = hardware_cell(load_cell_file(hardware_files), dry_run=True)
    with pytest.raises(CellError, match="calibrate it at the resolution it runs at"):
        cell.capture("overhead")
    cell.close()
