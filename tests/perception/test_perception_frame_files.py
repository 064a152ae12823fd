"""Frames from files: pairing colour with depth by stem, depth units, resizing, unreadable files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics
from binpick.perception.frame_files import FilePair, load_frame, pair_files, pair_key, read_depth

INTR = CameraIntrinsics(64, 48, 60.0, 60.0, 31.5, 23.5)


def test_pair_keys():
    assert pair_key(Path("bin-cam0.color.png")) == pair_key(Path("bin-cam0.depth.png")) == "bin-cam0"
    assert pair_key(Path("image_0003_rgb.png")) == pair_key(Path("image_0003_depth.png")) == "image_0003"
    assert pair_key(Path("a.png")) == pair_key(Path("a.npy")) == "a"


def test_pairs_in_one_folder_and_missing_depth(tmp_path):
    for name in ("a_rgb.png", "b_rgb.png"):
        cv2.imwrite(str(tmp_path / name), np.zeros((48, 64, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "a_depth.png"), np.full((48, 64), 900, np.uint16))
    pairs, missing = pair_files(tmp_path, tmp_path)
    assert pairs == [FilePair(tmp_path / "a_rgb.png", tmp_path / "a_depth.png")]
    assert missing and missing[0][0].endswith("b_rgb.png")
    with pytest.raises(ConfigError, match="does not exist"):
        pair_files(tmp_path / "nope")


def test_depth_units_holes_and_resizing(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), np.full((48, 64, 3), 90, np.uint8))
    d = np.full((24, 32), 800, np.uint16)
    d[0, 0] = 0
    cv2.imwrite(str(tmp_path / "a_depth.png"), d)
    assert "--depth-scale" in read_depth(tmp_path / "a_depth.png", None)[1]
    frame, why = load_frame(FilePair(tmp_path / "a.png", tmp_path / "a_depth.png"), INTR, np.eye(4), 0.001)
    assert why == "" and frame.depth_m.shape == (48, 64)
    assert frame.depth_m[0, 0] == 0 and frame.depth_m[1, 1] == 0 and frame.depth_m[10, 10] == pytest.approx(0.8)
    nan = np.full((48, 64), np.nan, np.float32)
    nan[5:, 5:] = 1.2
    np.save(tmp_path / "b.npy", nan)
    depth, _ = read_depth(tmp_path / "b.npy", None)
    assert depth[0, 0] == 0 and depth[10, 10] == pytest.approx(1.2)


def test_unreadable_files_give_a_reason(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"0" * 30)
    frame, why = load_frame(FilePair(tmp_path / "bad.png", None), INTR, np.eye(4), None)
    assert frame is None and "bad.png" in why and "not an image" in why
    cv2.imwrite(str(tmp_path / "big.png"), np.zeros((50, 64, 3), np.uint8))
    frame, why = load_frame(FilePair(tmp_path / "big.png", None), INTR, np.eye(4), None)
    assert frame is None and "64x48" in why
    cv2.imwrite(str(tmp_path / "ok.png"), np.zeros((48, 64, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "wide_depth.png"), np.zeros((30, 64), np.uint16))
    frame, why = load_frame(FilePair(tmp_path / "ok.png", tmp_path / "wide_depth.png"), INTR, np.eye(4), 0.001)
    assert frame is None and "aspect" in why
