"""From the cell's own photos: ROI masks match the cell's truth, labels match where the part is."""

import json

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.photo_config import PhotoSessionConfig
from binpick.cell.sim.photo_session import shoot_photos
from binpick.synth import series1_config, series2_config, synthesize
from binpick.synth.photo_folder import load_photo_folder
from binpick.synth.roi import segment_part


@pytest.mark.parametrize("part", ["cube", "bracket", "hinge_plate"])
def test_roi_mask_matches_the_cells_instance_mask(part):
    empty = SimCell(SimCellConfig(parts=(part,), n_parts=0, seed=1))
    background = empty.capture("overhead").rgb
    cell = SimCell(SimCellConfig(parts=(part,), n_parts=1, seed=1))
    cell.place_part(1, cell.config.bin.center_xy_m)
    photo = cell.capture("overhead").rgb
    truth = cell.render_truth("overhead")["instances"] == 1
    mask = segment_part(photo, background)
    iou = (mask & truth).sum() / (mask | truth).sum()
    assert iou >= 0.9, f"{part}: IoU {iou:.3f}"


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    out = tmp_path_factory.mktemp("photos")
    shoot_photos(out, PhotoSessionConfig(lights=("strong",), parts=("cube", "octagonal_prism"), board_views=3,
                                         backgrounds=1, interferent_parts=0, clutter=0, part_poses=1))
    return out


def test_more_part_poses_are_more_cutouts_of_the_same_class(tmp_path):
    shoot_photos(tmp_path, PhotoSessionConfig(lights=("strong",), parts=("cuboid",), board_views=3, backgrounds=1,
                                              interferent_parts=0, clutter=0, part_poses=2))
    inputs = load_photo_folder(tmp_path, 1, None)
    assert [p.name for p in inputs.parts] == ["cuboid", "cuboid/pose1/overhead_strong"]
    assert {p.class_id for p in inputs.parts} == {1}
    # the dropped cuboid shows another face or angle: its cut-out differs from the flat one
    assert inputs.parts[0].image.shape != inputs.parts[1].image.shape or \
        not np.array_equal(inputs.parts[0].image, inputs.parts[1].image)


def test_series1_labels_are_where_the_part_is(photos, tmp_path):
    inputs = load_photo_folder(photos, 1, None)
    assert [p.name for p in inputs.parts] == ["cube", "octagonal_prism"]
    cfg = series1_config(max_samples=40, write_masks=True, seed=3)
    synthesize(tmp_path / "ds", inputs.backgrounds, inputs.parts, view_size_m=inputs.view_size_m,
               no_distortion=True, config=cfg)
    import cv2

    checked = 0
    for line in (tmp_path / "ds" / "labels.jsonl").read_text().splitlines():
        rec = json.loads(line)
        mask = cv2.imread(str(tmp_path / "ds" / rec["file"].replace("images", "masks")), cv2.IMREAD_UNCHANGED) > 0
        ys, xs = np.nonzero(mask)
        if len(xs) < 30 or xs.min() == 0 or ys.min() == 0 or xs.max() == 255 or ys.max() == 255:
            continue  # cut by the image edge: its centroid is not the paste point
        m, n = rec["label_mn"]
        assert abs((xs.mean() + 0.5) / 256 - m) < 3 / 256 and abs((ys.mean() + 0.5) / 256 - n) < 3 / 256
        checked += 1
    assert checked >= 10


def test_series2_masks_cover_the_pasted_part(photos, tmp_path):
    inputs = load_photo_folder(photos, 2, None)
    cfg = series2_config(max_samples=10, seed=1)
    synthesize(tmp_path / "ds2", inputs.backgrounds, inputs.parts, view_size_m=inputs.view_size_m,
               no_distortion=True, config=cfg)
    import cv2

    for line in (tmp_path / "ds2" / "labels.jsonl").read_text().splitlines():
        rec = json.loads(line)
        mask = cv2.imread(str(tmp_path / "ds2" / rec["mask"]), cv2.IMREAD_UNCHANGED)
        assert set(np.unique(mask)) <= {0, 1, 2}
        assert (mask > 0).sum() == sum(p["visible_px"] for p in rec["parts"])


def test_synth_without_calibration_needs_the_explicit_flag(photos, tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "binpick.cli.main", "synth", "--photos", str(photos), "--out",
                        str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "--no-distortion" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_photos_give_the_parts_height_size_and_colour(photos):
    from binpick.perception.part_look import chromaticity
    from binpick.recipes.two_level import part_height
    from binpick.synth.photo_folder import part_pixels, part_silhouette_areas_m2

    manifest = json.loads((photos / "manifest.json").read_text())
    assert manifest["part_height_m"] == pytest.approx({"cube": 0.04, "octagonal_prism": manifest["part_height_m"]
                                                      ["octagonal_prism"]}, abs=2e-3)  # contact settles parts ~1 mm in
    assert part_height(photos) == pytest.approx((manifest["bin_floor_z_m"], max(manifest["part_height_m"].values())))
    inputs = load_photo_folder(photos, 1, None)
    areas = part_silhouette_areas_m2(inputs)
    assert len(areas) == 2 and all(a > 0 for a in areas)
    r, g = chromaticity(part_pixels(load_photo_folder(photos, 1, None)))
    assert 0 < r < 1 and 0 < g < 1 and r + g < 1


def test_a_folder_without_part_heights_names_the_fix(tmp_path):
    from binpick.errors import ConfigError
    from binpick.recipes.two_level import part_height

    (tmp_path / "manifest.json").write_text(json.dumps({"bin_floor_z_m": 0.01}))
    with pytest.raises(ConfigError, match="part_height_m.*controller.plane_z_m"):
        part_height(tmp_path)


@pytest.mark.parametrize("level, expected", [(1, 2400), (2, 600)])
def test_synth_writes_the_papers_counts_by_default_and_says_the_size_first(photos, tmp_path, level, expected):
    from typer.testing import CliRunner

    from binpick.cli.main import app

    out = tmp_path / f"level{level}"
    r = CliRunner().invoke(app, ["synth", "--photos", str(photos), "--out", str(out), "--no-distortion",
                                 "--variant", "A", "--level", str(level)])
    assert r.exit_code == 0, r.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["counts"]["samples"] == expected
    assert len((out / "labels.jsonl").read_text().splitlines()) == expected
    assert f"writing {expected:,} samples" in r.output and "MB" in r.output
    assert r.output.index("writing") < r.output.index(f"{expected} samples (")


def test_a_synthesis_that_would_not_fit_on_the_disk_is_refused_before_writing(tmp_path):
    from binpick.errors import ConfigError
    from binpick.synth.from_photos import check_disk, estimated_bytes

    assert estimated_bytes(2400, [], (256, 256)) == pytest.approx(2400 * 256 * 256 * 1.1, rel=1e-6)
    assert estimated_bytes(10, [(640, 480), (320, 240)], None) == int(10 * (640 * 480 + 320 * 240) / 2 * 1.1)
    with pytest.raises(ConfigError, match="fewer samples") as e:
        check_disk(tmp_path / "not" / "yet", 10**18, 1000)
    assert e.value.hint.key == "samples" and e.value.hint.scope == "synthesis"
    assert not (tmp_path / "not").exists()
    assert check_disk(tmp_path, 1000) > 1000
