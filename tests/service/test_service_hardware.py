"""``binpick serve`` on a hardware cell.yaml: the recipe onboarded on the cell itself (the empty-bin reference
captured from its camera), the robot socket answering LOOK / NEXT / RESULT over a folder camera and a dry-run
UR, the dashboard's robot status from the cell, and the CLI's refusals."""

import importlib.util
import json
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from binpick.service.client import VisionClient
from binpick.service.codes import Status

_spec = importlib.util.spec_from_file_location(
    "hardware_files", Path(__file__).resolve().parents[1] / "cell" / "hardware" / "conftest.py")
hardware_files = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hardware_files)


@pytest.fixture
def served(tmp_path, monkeypatch):
    from binpick.service.hardware_service import hardware_service
    from binpick.service.server import ServeOptions, start_service
    from binpick.service.sim_twin import Recording

    monkeypatch.setenv("BINPICK_CACHE", str(tmp_path / "cache"))
    # 3 empty-bin frames for the reference, then frames with a block; the arm's look from the tray sees the same
    cell_file = hardware_files.write_hardware_files(tmp_path, empty_frames=3, part_frames=12)
    said = []
    svc, cell = hardware_service("binpick", cell_file, [], dry_run=True,
                                 recording=Recording(tmp_path / "run", True, 5), say=said.append)
    running = start_service(svc, ServeOptions(http_port=0, robot_port=0, twin_port=0))
    yield running, cell, said, tmp_path
    running.stop()


def test_a_hardware_cell_serves_the_binpick_recipe(served):
    running, cell, said, tmp = served
    assert any("empty" in m for m in said)  # the reference was captured from the cell's camera
    client = VisionClient("127.0.0.1", running.robot_port)
    try:
        status, n = client.look()
        assert status == Status.OBJECT_FOUND and n >= 1
        status, pick = client.next()
        assert status == Status.OBJECT_FOUND
        p = pick.T_pick[:3, 3]
        assert abs(p[0] - 0.5) < 0.12 and abs(p[1]) < 0.1  # on the block, in the bin
        assert p[2] == pytest.approx(0.02 + 0.08, abs=0.01)  # its top: 8 cm above the floor
        np.testing.assert_allclose(pick.T_pick[:3, 2], [0, 0, -1], atol=0.1)  # the cup points down on a flat top
        assert client.result(True) == Status.OK
        assert client.status()
    finally:
        client.close()
    health = json.loads(urllib.request.urlopen(f"{running.url}/health", timeout=10).read())
    assert health
    assert (tmp / "run" / "cycles.sqlite").is_file()


def test_serve_refuses_a_hardware_file_beside_sim_settings(tmp_path):
    from typer.testing import CliRunner

    from binpick.cli.main import app

    cell_file = hardware_files.write_hardware_files(tmp_path)
    r = CliRunner().invoke(app, ["serve", "--cell", str(cell_file), "--cell", "faults.slip_rate=0.1", "--dry-run",
                                 "--http-port", "0", "--robot-port", "0"])
    assert r.exit_code == 2 and "names hardware drivers" in r.output
    r = CliRunner().invoke(app, ["serve", "--sim", "--cell", str(cell_file)])
    assert r.exit_code == 2 and "--sim serves the simulated cell" in r.output


def test_cell_check_cli_on_the_dry_run(tmp_path):
    from typer.testing import CliRunner

    from binpick.cli.main import app

    cell_file = hardware_files.write_hardware_files(tmp_path)
    r = CliRunner().invoke(app, ["cell", "check", "--cell", str(cell_file), "--dry-run", "--json",
                                 str(tmp_path / "check.json")])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "check.json").read_text())
    assert doc["passed"] and len(doc["checks"]) == 21
    r = CliRunner().invoke(app, ["cell", "check", "--cell", str(cell_file), "--no-motion"])
    assert r.exit_code == 2 and "binpick[ur]" in r.output  # without the dry run it needs ur_rtde
