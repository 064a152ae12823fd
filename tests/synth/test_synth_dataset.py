"""Dataset synthesis end to end: determinism, workers, resume, labels, occlusion, flips, errors."""


import cv2
import numpy as np
import json
from pathlib import Path

import pytest

from binpick.errors import CalibrationError, DatasetError, ImageError, SettingHint
from binpick.geometry.camera import CameraIntrinsics
from binpick.synth import AugmentConfig, InterferentSpec, PartSpec, SynthConfig, export_coco, synthesize
from binpick.synth.compose import composite, warp_cutout, paste_affine
from binpick.synth.inputs import premultiply

VIEW = (0.16, 0.12)  # metres covered by the 160 x 120 px background: 1 mm per px


def make_background(seed: int = 0, w: int = 160, h: int = 120) -> np.ndarray:
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    base = np.stack([60 + xx * 0.5, 80 + yy * 0.5, 70 + 0 * xx], -1)
    return np.clip(base + rng.normal(0, 6, (h, w, 3)), 0, 255).astype(np.uint8)


def make_disc(colour=(230, 40, 40), size: int = 32, radius: int = 12) -> np.ndarray:
    part = np.zeros((size, size, 4), np.uint8)
    c = (size - 1) / 2
    yy, xx = np.mgrid[0:size, 0:size]
    inside = (xx - c) ** 2 + (yy - c) ** 2 <= radius**2
    part[inside] = (*colour, 255)
    return part


def make_square(colour=(40, 200, 60), size: int = 20) -> np.ndarray:
    part = np.zeros((size, size, 4), np.uint8)
    cv2.rectangle(part, (2, 2), (size - 3, size - 3), (*colour, 255), -1)
    return part


@pytest.fixture
def inputs():
    return {
        "backgrounds": [make_background(0), make_background(1)],
        "parts": [PartSpec(make_disc(), 1, (0.032, 0.032), "disc"),
                  PartSpec(make_square(), 2, (0.020, 0.020), "square")],
        "view_size_m": VIEW,
    }


def small(level=1, **kw) -> SynthConfig:
    base = dict(level=level, n_x=4, n_y=3, n_theta=4, keep_fraction=0.5, grid="centered",
                image_size=(80, 60) if level == 1 else None)
    return SynthConfig(**{**base, **kw})


def run(out, inputs, cfg, **kw):
    return synthesize(out, inputs["backgrounds"], inputs["parts"], view_size_m=inputs["view_size_m"],
                      no_distortion=kw.pop("no_distortion", True), config=cfg, **kw)


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def labels(root: Path) -> list[dict]:
    return [json.loads(line) for line in (root / "labels.jsonl").read_text().splitlines()]


def read(path: Path) -> np.ndarray:
    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED)


RICH = dict(extra_parts=(0, 2), stains=(0, 2), primary_z="random", write_masks=True, write_instances=True,
            augment=AugmentConfig(p_brightness=0.5, p_gamma=0.5, p_noise=0.3, p_blur=0.3, p_hflip=0.5,
                                  p_vflip=0.5, p_channel_shuffle=0.3, p_contrast=0.5))


def test_layout_counts_and_manifest(tmp_path, inputs):
    rep = run(tmp_path / "d", inputs, small(), progress=True)
    root = tmp_path / "d"
    n = 2 * 2 * 4 * 3 * 4 // 2  # backgrounds x parts x n_theta x n_y x n_x x p
    assert rep.n_samples == n == len(labels(root)) == len(list((root / "images").glob("*.png")))
    man = json.loads((root / "manifest.json").read_text())
    assert man["complete"] and man["counts"]["samples"] == n and man["binpick_version"]
    assert all(len(b["sha256"]) == 64 for b in man["inputs"]["backgrounds"] + man["inputs"]["parts"])
    assert read(root / "images/000000.png").shape == (60, 80, 3) and not (root / "masks").exists()
    lab = labels(root)[0]
    assert lab["file"] == "images/000000.png" and 0 <= lab["label_mn"][0] <= 1
    assert {"eta", "mu", "theta_deg", "paste_px", "paste_m", "grid_ijk"} <= set(lab["parts"][0])


def test_same_seed_same_bytes_other_seed_differs_workers_independent(tmp_path, inputs):
    run(tmp_path / "a", inputs, small(2, seed=3, **RICH))
    run(tmp_path / "b", inputs, small(2, seed=3, **RICH), workers=2)
    run(tmp_path / "c", inputs, small(2, seed=4, **RICH))
    run(tmp_path / "s", inputs, small(2, seed=3, **RICH), workers=2, mp_context="spawn")
    a, b, c = files(tmp_path / "a"), files(tmp_path / "b"), files(tmp_path / "c")
    assert a == b == files(tmp_path / "s")
    assert a["labels.jsonl"] != c["labels.jsonl"] and a["images/000000.png"] != c["images/000000.png"]


@pytest.mark.parametrize("workers", [1, 2])
def test_resume_after_interruption_is_identical(tmp_path, inputs, workers):
    cfg = small(2, **RICH)
    run(tmp_path / "full", inputs, cfg)

    def stop_after(done, total):
        if done >= 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "part", inputs, cfg, progress=stop_after, workers=workers)
    assert not (tmp_path / "part/labels.jsonl").exists()
    (tmp_path / "part/images/.000030.png.123.tmp").write_bytes(b"junk")  # a write cut short
    rep = run(tmp_path / "part", inputs, cfg, workers=workers)
    assert rep.n_reused >= 7 and rep.n_rendered + rep.n_reused == rep.n_samples
    assert files(tmp_path / "full") == files(tmp_path / "part")
    assert run(tmp_path / "part", inputs, cfg).n_rendered == 0
    with pytest.raises(DatasetError, match="another config"):
        run(tmp_path / "part", inputs, small(2, seed=9))


def test_series1_point_is_mask_centroid(tmp_path, inputs):
    run(tmp_path / "d", inputs, small(1, n_theta=12, write_masks=True))
    for lab in labels(tmp_path / "d"):
        mask = read(tmp_path / "d" / lab["mask"])
        vv, uu = np.nonzero(mask)
        u, v = lab["parts"][0]["paste_px"]
        assert abs(uu.mean() - u) < 1 and abs(vv.mean() - v) < 1
        assert lab["label_mn"] == pytest.approx([(u + 0.5) / 80, (v + 0.5) / 60], abs=1e-6)


def test_series2_mask_is_the_pasted_alpha_region(tmp_path, inputs):
    inputs["parts"] = inputs["parts"][:1]
    run(tmp_path / "d", inputs, small(2, n_theta=1, keep_fraction=1.0))  # θ = 360°: no rotation
    alpha = make_disc()[..., 3] >= 128
    for lab in labels(tmp_path / "d"):
        mask = read(tmp_path / "d" / lab["mask"])
        u, v = lab["parts"][0]["paste_px"]
        x0, y0 = int(round(u - 15.5)), int(round(v - 15.5))
        expect = np.zeros((120, 160), bool)
        expect[y0:y0 + 32, x0:x0 + 32] = alpha
        np.testing.assert_array_equal(mask == 1, expect)
        assert lab["parts"][0]["eta"] == [1.0, 1.0] and lab["parts"][0]["visible_px"] == alpha.sum()


def test_occluded_part_loses_covered_pixels():
    canvas = np.zeros((40, 40, 3), np.uint8)
    inst = np.zeros((40, 40), np.uint16)
    lower, upper = premultiply(make_square(size=20)), premultiply(make_square((0, 0, 255), size=20))
    for pid, (cut, c) in enumerate([(lower, (14.5, 14.5)), (upper, (24.5, 24.5))], start=1):
        o, patch = warp_cutout(cut, paste_affine((20, 20), c, 0.0, (1, 1)), (40, 40))
        composite(canvas, inst, o, patch, pid)  # squares cover px 7..22 (lower) and 17..32 (upper)
    assert (inst[17:33, 17:33] == 2).all() and (inst[7:23, 7:17] == 1).all() and (inst[7:17, 7:23] == 1).all()
    assert (inst == 1).sum() == 16 * 16 - 6 * 6 and (inst == 2).sum() == 16 * 16
    assert (canvas[25, 25] == (0, 0, 255)).all()


def test_multi_part_labels_agree_with_instance_maps(tmp_path, inputs):
    inter = [InterferentSpec(make_square((250, 250, 0), 24), (0.024, 0.024), "lid")]
    cfg = small(2, **{**RICH, "interferents": (1, 2)})
    synthesize(tmp_path / "d", inputs["backgrounds"], inputs["parts"], view_size_m=VIEW, no_distortion=True,
               config=cfg, interferents=inter)
    for lab in labels(tmp_path / "d"):
        inst, mask = read(tmp_path / "d" / lab["instances"]), read(tmp_path / "d" / lab["mask"])
        assert inst.dtype == np.uint16 and lab["interferents"]
        for p in lab["parts"]:
            assert (inst == p["instance"]).sum() == p["visible_px"]
            assert (mask[inst == p["instance"]] == p["class_id"]).all()
        assert ((mask > 0) == (inst > 0)).all() and lab["parts"][0]["primary"]


def test_flips_move_image_mask_and_label(tmp_path, inputs):
    run(tmp_path / "a", inputs, small(2))
    run(tmp_path / "b", inputs, small(2, augment=AugmentConfig(p_hflip=1.0)))
    run(tmp_path / "c", inputs, small(2, augment=AugmentConfig(p_vflip=1.0)))
    for la, lb, lc in zip(labels(tmp_path / "a"), labels(tmp_path / "b"), labels(tmp_path / "c")):
        ia, ib, ic = (read(tmp_path / d / la["file"]) for d in "abc")
        np.testing.assert_array_equal(ib, ia[:, ::-1])
        np.testing.assert_array_equal(ic, ia[::-1])
        np.testing.assert_array_equal(read(tmp_path / "b" / lb["mask"]), read(tmp_path / "a" / la["mask"])[:, ::-1])
        (ua, va), (ub, vb), (uc, vc) = (x["parts"][0]["paste_px"] for x in (la, lb, lc))
        assert (ub, vb) == pytest.approx((159 - ua, va)) and (uc, vc) == pytest.approx((ua, 119 - va))
        assert lb["label_mn"][0] == pytest.approx(1 - la["label_mn"][0]) and lb["augment"] == {"hflip": True}


def test_distortion_mu_recorded(tmp_path, inputs):
    cam = CameraIntrinsics(160, 120, 150.0, 150.0, 79.5, 59.5, (-0.3, 0.1, 0, 0, 0))
    synthesize(tmp_path / "d", inputs["backgrounds"], inputs["parts"], view_size_m=VIEW, camera=cam,
               config=small(2))
    for lab in labels(tmp_path / "d"):
        p = lab["parts"][0]
        x, y = (p["paste_px_background"][0] - 79.5) / 150, (p["paste_px_background"][1] - 59.5) / 150
        r2 = x * x + y * y
        assert p["mu"][0] == pytest.approx(1 - 0.6 * x * x + 0.4 * x * x * r2 - 0.3 * r2 + 0.1 * r2 * r2, abs=1e-6)
        assert p["mu"][0] < 1 and p["eta"][0] == pytest.approx(p["mu"][0], abs=1e-5)  # base ratio is 1 here


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # inside pycocotools' decode, numpy 2
def test_coco_round_trip(tmp_path, inputs):
    import pycocotools.mask as mask_util

    run(tmp_path / "d", inputs, small(2, **RICH))
    stats = export_coco(tmp_path / "d", tmp_path / "coco.json")
    coco = json.loads((tmp_path / "coco.json").read_text())
    assert stats["annotations"] == len(coco["annotations"]) > stats["images"] > 0
    assert {c["id"] for c in coco["categories"]} == {1, 2}
    byimg = {im["id"]: im for im in coco["images"]}
    for ann in coco["annotations"]:
        inst = read(tmp_path / "d" / f"instances/{ann['image_id']:06d}.png")
        rle = {**ann["segmentation"], "counts": ann["segmentation"]["counts"].encode()}
        np.testing.assert_array_equal(mask_util.decode(rle).astype(bool), inst == ann["instance"])
        assert byimg[ann["image_id"]]["width"] == 160
    run(tmp_path / "s1", inputs, small(1))
    with pytest.raises(DatasetError, match="write_instances=True"):
        export_coco(tmp_path / "s1", tmp_path / "x.json")


# ----------------------------------------------------------------------------- bad input


def one_line(excinfo) -> str:
    msg = str(excinfo.value)
    assert "\n" not in msg
    return msg


def test_missing_calibration(tmp_path, inputs):
    with pytest.raises(CalibrationError) as e:
        run(tmp_path / "d", inputs, small(), no_distortion=False)
    assert "(no_distortion=true)" in one_line(e) and "calibrate" in one_line(e) and "--" not in one_line(e)
    assert e.value.hint == SettingHint("no_distortion", "true", "synthesis")


@pytest.mark.parametrize("case, match", [
    ("too_big", "larger than the background"), ("empty", "empty mask"),
    ("rgb", "RGBA"), ("grey_bg", "greyscale"), ("unreadable_part", "not a readable image"),
])
def test_bad_inputs_are_one_line_errors(tmp_path, inputs, case, match):
    bgs, parts = inputs["backgrounds"], inputs["parts"]
    if case == "too_big":
        parts = [PartSpec(make_disc(), 1, (0.2, 0.03), "huge.png")]
    elif case == "empty":
        parts = [PartSpec(np.zeros((8, 8, 4), np.uint8), 1, (0.01, 0.01), "blank.png")]
    elif case == "rgb":
        parts = [PartSpec(make_disc()[..., :3].copy(), 1, (0.01, 0.01), "noalpha.png")]
    elif case == "grey_bg":
        cv2.imwrite(str(tmp_path / "grey.png"), bgs[0][..., 0])
        bgs = [tmp_path / "grey.png"]
    elif case == "unreadable_part":
        (tmp_path / "bad.png").write_bytes(b"not a png")
        parts = [PartSpec(tmp_path / "bad.png", 1, (0.01, 0.01))]
    with pytest.raises(ImageError) as e:
        synthesize(tmp_path / "d", bgs, parts, view_size_m=VIEW, no_distortion=True, config=small())
    msg = one_line(e)
    assert match in msg
    assert any(s in msg for s in ("huge.png", "blank.png", "noalpha.png", "grey.png", "bad.png"))


def test_corrupt_background_is_skipped_and_counted(tmp_path, inputs):
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), inputs["backgrounds"][0][..., ::-1])
    (tmp_path / "corrupt.jpg").write_bytes(b"\xff\xd8 truncated")
    bgs = [tmp_path / "corrupt.jpg", good, tmp_path / "missing.png"]
    rep = synthesize(tmp_path / "d", bgs, inputs["parts"], view_size_m=VIEW, no_distortion=True, config=small())
    man = json.loads((tmp_path / "d/manifest.json").read_text())
    assert man["counts"]["skipped_backgrounds"] == 2 == len(rep.skipped_backgrounds)
    assert "corrupt.jpg" in man["inputs"]["skipped_backgrounds"][0]["name"]
    with pytest.raises(DatasetError) as e:
        synthesize(tmp_path / "e", bgs[::2], inputs["parts"], view_size_m=VIEW, no_distortion=True, config=small())
    assert "no usable background" in one_line(e)


def test_bench_smoke(tmp_path):
    from binpick.synth import bench_synthesis

    r = bench_synthesis(workers=1, n_series1=8, n_series2=2, n_series1_1proc=4, tmp_dir=tmp_path)
    assert r["series1_img_per_s"] > 0 and r["series2_img_per_s"] > 0 and r["series1_img_per_s_1proc"] > 0
