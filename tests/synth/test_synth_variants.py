"""Seed 000's dataset variants A–D (Table 1) from a photo folder: backgrounds, interferents, manifest."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from binpick.cell.sim.photo_config import PhotoSessionConfig, background_light_names
from binpick.cell.sim.photo_session import shoot_photos
from binpick.errors import UnknownNameError
from binpick.synth import SynthConfig, get_variant, synthesize, variant_config
from binpick.synth.photo_folder import load_photo_folder
from binpick.synth.roi import segment_part

CAMERAS = ("overhead", "wrist_left", "wrist_right")


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """A small session: one target, one other built-in part and two clutter objects as interferents."""
    out = tmp_path_factory.mktemp("variant_photos")
    shoot_photos(out, PhotoSessionConfig(parts=("bracket",), board_views=0, interferent_parts=1, clutter=2))
    return out


def test_the_session_shoots_eight_backgrounds_per_camera_and_the_interferents(photos):
    m = json.loads((photos / "manifest.json").read_text())
    names = background_light_names(PhotoSessionConfig())
    assert names == ("strong", "weak", "mixed", "varied_01", "varied_02", "varied_03", "varied_04", "varied_05")
    means = []
    for cam in CAMERAS:
        stems = [p.stem for p in (photos / "backgrounds" / cam).glob("*.png")]
        assert sorted(s for s in stems if "@" not in s) == sorted(names)
        # the wrist pair also shoots every light from 4 more poses over the bin
        assert len(stems) == (8 if cam == "overhead" else 8 * 5)
    for name in names:
        means.append(cv2.imread(str(photos / "backgrounds/overhead" / f"{name}.png")).mean())
    assert len({round(v, 1) for v in means}) == 8  # eight different lights
    assert means[1] < min(means[0], *means[2:])  # weak is the darkest
    assert set(m["background_lights"]) == set(names[2:])  # requested lights are described in the cell config
    assert sorted(m["interferents"]) == ["clutter_01", "clutter_02", "cube"]
    assert len(m["files"]["interferents"]) == 3 * 3 and len(m["files"]["backgrounds"]) == 2 * 3
    for name in m["interferents"]:
        for cam in CAMERAS:
            assert (photos / "interferents" / name / f"{cam}_strong.png").is_file()


def _rgb(path) -> np.ndarray:
    return cv2.imread(str(path))[..., ::-1].copy()


@pytest.mark.parametrize("name", ["cube", "clutter_01", "clutter_02"])
def test_roi_of_an_interferent_photo_is_a_sensible_mask(photos, name):
    m = json.loads((photos / "manifest.json").read_text())
    fx = json.loads((photos / "sim_truth.json").read_text())["cameras"]["overhead"]["K"][0][0]
    photo = _rgb(photos / "interferents" / name / "overhead_strong.png")
    mask = segment_part(photo, _rgb(photos / "backgrounds/overhead/strong.png"))
    ys, xs = np.nonzero(mask)
    assert abs(xs.mean() - 319.5) < 20 and abs(ys.mean() - 239.5) < 20  # the object lies at the bin centre
    n, _ = cv2.connectedComponents(mask.astype(np.uint8))
    assert n == 2  # one blob
    info = m["interferents"][name]
    px_per_m = fx / m["plane_distance_m"]["overhead"]
    if info["kind"] == "clutter":
        sx, sy, _ = info["size_m"]
        footprint = {"box": 4 * sx * sy, "sphere": np.pi * sx**2, "cylinder": 4 * sx * sy,
                     "capsule": 4 * sx * sy + np.pi * sx**2}[info["shape"]]
    else:  # the cube, 40 mm edge
        footprint = 0.040**2
    expected = footprint * px_per_m**2
    assert 0.75 * expected < mask.sum() < 1.5 * expected, (name, mask.sum(), expected)


@pytest.mark.parametrize("variant,bgs,n_inter", [("A", ["strong"], 0), ("B", ["weak"], 0),
                                                 ("C", None, 0), ("D", None, 3)])
def test_each_variant_picks_its_backgrounds_and_interferents(photos, variant, bgs, n_inter):
    inputs = load_photo_folder(photos, 1, None, variant=variant)
    expected = bgs or ["strong", "weak", "mixed", "varied_01", "varied_02", "varied_03", "varied_04", "varied_05"]
    assert [p.stem for p in inputs.backgrounds] == expected and inputs.warnings == ()
    assert len(inputs.interferents) == n_inter and inputs.variant == variant
    cfg = inputs.config(1, seed=2)
    assert cfg.variant == variant and (cfg.interferents[1] > 0) == (variant == "D") and cfg.n_x == 20
    assert (cfg.stains[1] > 0) == (variant == "D")


def test_variant_b_cuts_the_part_from_its_weak_light_photo(photos):
    strong = load_photo_folder(photos, 1, None, variant="A").parts[0].image
    weak = load_photo_folder(photos, 1, None, variant="B").parts[0].image
    a_s, a_w = strong[..., 3] > 0, weak[..., 3] > 0
    assert strong[..., :3][a_s].mean() > 1.5 * weak[..., :3][a_w].mean()


def _synth(inputs, out, **kw):
    cfg = inputs.config(1, seed=4, max_samples=12, **kw)
    synthesize(out, inputs.backgrounds, inputs.parts, view_size_m=inputs.view_size_m, no_distortion=True,
               config=cfg, interferents=inputs.interferents, variant_info=inputs.variant_info(),
               warnings=inputs.warnings)
    return json.loads((out / "manifest.json").read_text())


def test_manifest_records_the_variant_and_d_pastes_interferents(photos, tmp_path):
    a = _synth(load_photo_folder(photos, 1, None, variant="A"), tmp_path / "a")
    d = _synth(load_photo_folder(photos, 1, None, variant="D"), tmp_path / "d")
    assert a["config"]["variant"] == "A" and a["variant"]["name"] == "A" and a["variant"]["backgrounds_used"] == [
        "strong.png"]
    assert d["config"]["variant"] == "D" and d["variant"]["interferents_used"] == ["clutter_01", "clutter_02",
                                                                                  "cube"]
    assert a["counts"]["backgrounds"] == 1 and d["counts"]["backgrounds"] == 8 and d["counts"]["interferents"] == 3
    assert d["counts"]["combinations"] == 8 * a["counts"]["combinations"]  # paper: C, D are 8x A, B
    assert d["warnings"] == [] and d["counts"]["warnings"] == 0
    labels = [json.loads(s) for s in (tmp_path / "d" / "labels.jsonl").read_text().splitlines()]
    assert sum(len(r["interferents"]) for r in labels) > 0 and sum(r["stains"] for r in labels) > 0
    labels_a = [json.loads(s) for s in (tmp_path / "a" / "labels.jsonl").read_text().splitlines()]
    assert all(not r["interferents"] and r["stains"] == 0 for r in labels_a)


def test_a_folder_without_interferents_makes_d_with_stains_only_and_a_warning(photos, tmp_path):
    user = tmp_path / "user"
    shutil.copytree(photos, user, ignore=shutil.ignore_patterns("interferents"))
    inputs = load_photo_folder(user, 1, None, variant="D")
    assert inputs.interferents == () and len(inputs.warnings) == 1 and "stains only" in inputs.warnings[0]
    cfg = inputs.config(1)
    assert cfg.interferents == (0, 0) and cfg.stains == get_variant("D").stains
    m = _synth(inputs, tmp_path / "ds")
    assert m["counts"]["warnings"] == 1 and m["counts"]["interferents"] == 0 and "stains only" in m["warnings"][0]
    assert m["variant"]["interferents_available"] is False


def test_a_user_folder_with_other_names_picks_the_brightest_and_darkest(tmp_path):
    rng = np.random.default_rng(0)
    (tmp_path / "backgrounds/overhead").mkdir(parents=True)
    for name, level in (("morning", 90), ("noon", 200), ("night", 25)):
        img = np.clip(rng.normal(level, 5, (120, 160, 3)), 0, 255).astype(np.uint8)
        cv2.imwrite(str(tmp_path / "backgrounds/overhead" / f"{name}.png"), img)
        part = img.copy()
        cv2.circle(part, (80, 60), 18, (40, 200, 240), -1)
        (tmp_path / "parts/disc").mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(tmp_path / "parts/disc" / f"overhead_{name}.png"), part)
    a = load_photo_folder(tmp_path, 1, None, variant="A")
    b = load_photo_folder(tmp_path, 1, None, variant="B")
    c = load_photo_folder(tmp_path, 1, None, variant="C")
    assert [p.stem for p in a.backgrounds] == ["noon"] and "brightest" in a.warnings[0]
    assert [p.stem for p in b.backgrounds] == ["night"] and "darkest" in b.warnings[0]
    assert len(c.backgrounds) == 3 and "asks for 8 backgrounds" in c.warnings[0]


def test_an_unknown_variant_lists_the_choices(tmp_path):
    with pytest.raises(UnknownNameError, match="A, B, C, D"):
        get_variant("E")
    with pytest.raises(UnknownNameError):
        SynthConfig(variant="paper")
    with pytest.raises(UnknownNameError):
        variant_config("Z", 1)
    from binpick.cli.main import app

    r = CliRunner().invoke(app, ["synth", "--photos", str(tmp_path), "--out", str(tmp_path / "x"),
                                 "--no-distortion", "--variant", "E"])
    assert r.exit_code == 2 and "A, B, C, D" in r.output
