"""Nothing above the cell imports MuJoCo."""

import subprocess
import sys


def test_control_and_geometry_do_not_import_mujoco():
    code = (
        "import sys\n"
        "import binpick.cell.interface, binpick.cell.truth, binpick.cell.workspace\n"
        "import binpick.bench.oracle, binpick.control.suction_pick, binpick.bench.episodes\n"
        "import binpick.geometry.camera, binpick.geometry.transforms, binpick.geometry.trajectory\n"
        "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith('mujoco.') or m == 'mink']\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
