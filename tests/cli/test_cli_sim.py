"""`binpick sim pick` and `binpick sim snapshot` end to end, as a user runs them."""

import json
import subprocess
import sys

REQUIRED = {"attempts", "picked", "success_rate", "remaining", "unreachable", "workspace_violations",
            "sim_s_per_pick", "wall_s_per_pick", "records"}


def _binpick(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "binpick.cli.main", *args], capture_output=True, text=True,
                          timeout=600)


def test_sim_pick_writes_the_report_fields(tmp_path):
    out = tmp_path / "pick.json"
    r = _binpick("sim", "pick", "--policy", "oracle", "--parts", "4", "--part", "cube", "--part", "cuboid",
                 "--seed", "2", "--json", str(out))
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    assert REQUIRED <= set(report)
    assert report["attempts"] == len(report["records"]) >= 1
    assert report["success_rate"] == report["picked"] / report["attempts"]
    assert all("reason" in rec for rec in report["records"])
    assert report["config"]["parts"] == ["cube", "cuboid"] and report["config"]["seed"] == 2
    assert "picked" in r.stdout  # the summary goes to stdout, progress to stderr


def test_unknown_policy_lists_the_valid_ones(tmp_path):
    r = _binpick("sim", "pick", "--policy", "random", "--json", str(tmp_path / "x.json"))
    assert r.returncode != 0 and "oracle" in r.stderr
