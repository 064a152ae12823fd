"""Recorded cycles: the SQLite records survive a kill; snapshots are whole folders, newest kept."""

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np

from binpick.cell.description import description_from_dict, description_to_dict
from binpick.service.cycle_db import CycleDB, read_statistics


def test_db_rows_survive_sigkill(tmp_path):
    db_path = tmp_path / "cycles.sqlite"
    code = textwrap.dedent(f"""
        import sys, time
        from binpick.service.cycle_db import CycleDB
        db = CycleDB({str(db_path)!r})
        for i in range(40):
            row = db.add(i, "binpick", "object_found", {{"score": 0.5}}, 1.0, 2.0, 0.5, None)
            db.set_outcome(row, i % 2 == 0, "picked" if i % 2 == 0 else "no_seal")
        print("written", flush=True)
        time.sleep(60)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "written"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    s = read_statistics(db_path)
    assert s["picked"] == 20 and s["failed"] == 20 and s["looks"] == 40
    assert s["failure_reasons"] == {"no_seal": 20}
    CycleDB(db_path).add(99, "binpick", "bin_empty")  # still writable after the kill


def test_description_round_trip():
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig

    cell = SimCell(SimCellConfig(n_parts=0))
    try:
        d = cell.describe()
    finally:
        cell.rig.close()
    back = description_from_dict(description_to_dict(d))
    assert back.identity() == d.identity()
    np.testing.assert_array_equal(back.cameras[0].T_mount_camera, d.cameras[0].T_mount_camera)


def test_snapshot_retention_and_read_back(tmp_path):
    from binpick.cell.description import BinRegion, CameraModel, CellDescription, ToolDescription
    from binpick.cell.interface import Frame
    from binpick.geometry.camera import CameraIntrinsics
    from binpick.service.snapshots import SnapshotStore, read_snapshot, snapshot_folders

    intr = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
    desc = CellDescription((CameraModel("overhead", intr, "fixed", np.eye(4), True),), ToolDescription("suction"),
                           BinRegion((0.5, 0.0), (0.3, 0.2), 0.0, 0.1), BinRegion((0.0, 0.5), (0.2, 0.2), 0.0, 0.1))
    store = SnapshotStore(tmp_path, keep=3)
    rng = np.random.default_rng(0)
    for i in range(1, 6):
        frame = Frame("overhead", rng.integers(0, 255, (24, 32, 3), dtype=np.uint8),
                      rng.uniform(0.5, 1, (24, 32)).astype(np.float32), intr, np.eye(4), float(i))
        store.save(i, frame, desc, {"look_id": i, "camera": "overhead", "candidates": []})
    folders = snapshot_folders(tmp_path)
    assert [f.name for f in folders] == ["00000003", "00000004", "00000005"]
    snap = read_snapshot(folders[-1])
    np.testing.assert_array_equal(snap.frame.rgb, frame.rgb)
    np.testing.assert_array_equal(snap.frame.depth_m, frame.depth_m)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
