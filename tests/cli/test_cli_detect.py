"""`binpick detect` on real RGB-D frames (the shared arc-bins and uois-tabletop data; skipped where absent)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from binpick.cli.main import app

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
SETS = {
    "arc-bins": ("cam0.yaml", "0.0001"),
    "uois-tabletop": ("camera.yaml", "0.001"),
}


def _run(*args: str):
    return CliRunner().invoke(app, ["detect", *args])


@pytest.mark.parametrize("name", sorted(SETS))
def test_detect_on_real_frames(name, tmp_path):
    folder = DATA / name
    if not folder.is_dir():
        pytest.skip(f"shared real frames {folder} not found")
    cam, scale = SETS[name]
    out_json = tmp_path / "det.json"
    r = _run("--rgb", str(folder), "--depth", str(folder), "--depth-scale", scale, "--camera", str(folder / cam),
             "--out", str(tmp_path / "overlays"), "--json", str(out_json))
    assert r.exit_code == 0, r.output
    doc = json.loads(out_json.read_text())
    assert doc["counts"]["skipped"] == 0 and doc["counts"]["images"] >= 6
    assert doc["counts"]["candidates"] > 0
    for im in doc["images"]:
        assert Path(im["overlay"]).is_file()
        depth = cv2.imread(im["depth_file"], cv2.IMREAD_UNCHANGED).astype(float) * float(scale)
        assert (depth == 0).any()  # the real frames have holes
        for c in im["candidates"]:
            u, v = (int(round(x)) for x in c["uv_px"])
            assert depth[v, u] > 0, f"{im['file']}: candidate at {u},{v} on a hole"
            p = np.asarray(c["point_camera_m"])
            assert abs(p[2] - depth[v, u]) < 0.03  # on the measured surface (smoothed)
            assert np.isclose(np.linalg.norm(c["normal_camera"]), 1.0, atol=1e-3)
            assert "point_base_m" not in c


def test_detect_with_pose_gives_base_points_and_skips_corrupt_files(tmp_path):
    folder = DATA / "arc-bins"
    if not folder.is_dir():
        pytest.skip(f"shared real frames {folder} not found")
    work = tmp_path / "frames"
    work.mkdir()
    for f in ("bin-cam0.color.png", "bin-cam0.depth.png"):
        shutil.copy(folder / f, work / f)
    (work / "broken.color.png").write_bytes((folder / "bin-cam0.color.png").read_bytes()[:500])  # truncated
    shutil.copy(folder / "bin-cam0.depth.png", work / "broken.depth.png")
    (work / "lonely.color.png").write_bytes((folder / "bin-cam0.color.png").read_bytes())  # no depth
    out_json = tmp_path / "det.json"
    r = _run("--rgb", str(work), "--depth", str(work), "--depth-scale", "0.0001", "--camera",
             str(folder / "cam0.yaml"), "--pose", str(folder / "cam0.T_world_camera.txt"),
             "--empty", str(folder / "empty-cam0.depth.png"), "--json", str(out_json))
    assert r.exit_code == 0, r.output
    doc = json.loads(out_json.read_text())
    assert doc["counts"] == {"images": 1, "skipped": 2, "candidates": len(doc["images"][0]["candidates"])}
    reasons = {Path(s["file"]).name: s["reason"] for s in doc["skipped"]}
    assert "not an image" in reasons["broken.color.png"] and "no depth file" in reasons["lonely.color.png"]
    T = np.loadtxt(folder / "cam0.T_world_camera.txt")
    for c in doc["images"][0]["candidates"]:
        p_cam = np.r_[c["point_camera_m"], 1.0]
        assert np.allclose(T @ p_cam, np.r_[c["point_base_m"], 1.0], atol=1e-4)


def test_detect_bad_inputs_are_one_line_errors(tmp_path):
    img = tmp_path / "a.png"
    cv2.imwrite(str(img), np.zeros((48, 64, 3), np.uint8))
    cam = tmp_path / "cam.yaml"
    cam.write_text("not: [a, camera")
    r = _run("--rgb", str(img), "--camera", str(cam), "--json", str(tmp_path / "o.json"))
    assert r.exit_code == 2 and "camera file" in r.output and "calibrate camera" in r.output
    r = _run("--rgb", str(img), "--camera", str(cam), "--recipe", "two-level", "--json", str(tmp_path / "o.json"))
    assert r.exit_code == 2 and "cannot run on image files" in r.output and "binpick" in r.output
    assert not (tmp_path / "o.json").exists()
