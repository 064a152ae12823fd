"""The digital twin end to end: the reference client, as the robot program, empties a simulated bin through
``serve --sim``'s sockets; the dashboard renders in headless Chromium; the recorded cycles replay exactly;
``binpick stats`` reads the records."""

import dataclasses
import json
import shutil
import subprocess
import time
import urllib.request

import pytest

pytest.importorskip("mujoco")

from binpick.service.client import RobotClient, VisionClient, pick_until_empty  # noqa: E402
from binpick.service.codes import Status  # noqa: E402


@pytest.fixture(scope="module")
def twin(tmp_path_factory):
    """``serve --sim`` in this process: the same builder and front ends as the command, on free ports."""
    from binpick.cell.camera_files import write_intrinsics, write_pose
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.service.server import ServeOptions, start_service
    from binpick.service.sim_twin import Recording, sim_service

    tmp = tmp_path_factory.mktemp("twin")
    mp = pytest.MonkeyPatch()
    mp.setenv("BINPICK_CACHE", str(tmp / "cache"))
    probe = SimCell(SimCellConfig(n_parts=0))  # the camera files a calibration would have written
    try:
        cam = probe.describe().camera("overhead")
    finally:
        probe.rig.close()
    write_intrinsics(tmp / "overhead.yaml", cam.intrinsics)
    write_pose(tmp / "overhead.pose.yaml", "T_base_camera", cam.T_mount_camera)
    (tmp / "cell.yaml").write_text("cameras:\n  overhead: {driver: sim, intrinsics: overhead.yaml, "
                                   "pose: overhead.pose.yaml, mount: fixed}\n")
    cfg = SimCellConfig(parts=("cuboid", "cube", "octagonal_prism"), n_parts=6, seed=3,
                        calibration=str(tmp / "cell.yaml"))
    svc, cell, sim = sim_service("binpick", cfg, [], recording=Recording(tmp / "run", True, 5))
    running = start_service(svc, ServeOptions(http_port=0, robot_port=0, twin_port=0), twin_cell=cell)
    (tmp / "run" / "serve.json").write_text(json.dumps({"args": {
        "recipe": "binpick", "parts": 6, "part": list(cfg.parts), "light": "strong", "seed": 3,
        "contamination": False, "cell": [str(tmp / "cell.yaml")], "set": []}}))
    yield running, sim, tmp
    running.stop()
    mp.undo()


@pytest.mark.slow
def test_reference_client_empties_the_bin(twin):
    running, sim, _tmp = twin
    with VisionClient("127.0.0.1", running.robot_port) as v, RobotClient("127.0.0.1", running.twin_port) as r:
        assert r.call("MOVEL 0 0 -500 0 3.14159 0")[0] == Status.MOTION_FAILED  # below the workspace: refused
        run = pick_until_empty(v, r)
    assert run.stop == "bin_empty", run
    assert run.attempts >= 6 and run.success_rate >= 0.95, run
    states = sim.part_states()  # scored after the run, never read by it
    assert sum(s.status == "in_tray" for s in states) == len(states) == 6


@pytest.mark.slow
def test_dashboard_renders_in_headless_chromium(twin):
    running, _sim, tmp = twin
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (make test installs it)")
    with VisionClient("127.0.0.1", running.robot_port) as v:  # at least one look to draw
        v.look()
    out = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=8000",
                          f"--user-data-dir={tmp / 'chromium'}", "--dump-dom", running.url + "/"],
                         capture_output=True, text=True, timeout=120)
    dom = out.stdout
    assert 'id="history"' in dom, out.stderr[-2000:]
    assert 'data-loaded="1"' in dom  # the overlay image loaded
    assert dom.count('class="cycle"') >= 1  # the history table has rows
    assert 'data-refreshed="' in dom


@pytest.mark.slow
def test_recorded_cycles_replay_and_stats(twin):
    from typer.testing import CliRunner

    from binpick.cli.main import app
    from binpick.service.snapshots import snapshot_folders

    running, _sim, tmp = twin
    with VisionClient("127.0.0.1", running.robot_port) as v:
        v.look()
    folders = snapshot_folders(tmp / "run" / "snapshots")
    assert 1 <= len(folders) <= 5  # the retention limit
    look = json.loads((folders[-1] / "look.json").read_text())
    assert {"candidates", "order", "timings_ms", "T_base_tool", "recipe", "status"} <= set(look)
    r = CliRunner().invoke(app, ["replay", str(tmp / "run"), "--json", str(tmp / "replay.json")])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp / "replay.json").read_text())
    assert doc["cycles"] == len(folders) and doc["all_reproduced"], doc
    r = CliRunner().invoke(app, ["stats", str(tmp / "run"), "--json", str(tmp / "stats.json")])
    assert r.exit_code == 0, r.output
    stats = json.loads((tmp / "stats.json").read_text())
    assert stats["looks"] >= 1
    with urllib.request.urlopen(running.url + "/statistics") as resp:
        assert json.loads(resp.read())["looks"] == stats["looks"]
