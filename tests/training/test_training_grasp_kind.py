"""Seed 003's grasp kind: label-correct augmentation, the tried-bin-only loss, metrics, a small training run."""

import json
import math

import cv2
import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from binpick.atomic_io import write_json_atomic, write_png_atomic
from binpick.cli.main import app
from binpick.errors import DatasetError
from binpick.models import Predictor
from binpick.perception.grasp_angles import (
    N_ANGLE_BINS,
    angle_difference_rad,
    angle_to_bin,
    bin_to_angle,
)
from binpick.perception.grasp_scoring import choose_grasp, score_patches
from binpick.perception.pose_symmetries import PatchSymmetry, apply_to_patch
from binpick.synth.grasp_augment import (
    GRASP_SYMMETRIES,
    augment_grasp_sample,
    transform_grasp_angle,
    transform_grasp_bin,
)
from binpick.training import TrainConfig, default_train_config, train_model
from binpick.training.data import read_index
from binpick.training.grasp_task import (
    augment_grasp_batch,
    binary_auc,
    grasp_loss,
    grasp_metrics,
    load_grasp,
    parse_grasp_label,
)
from binpick.training.toy import draw_bar, write_toy_grasp_dataset

# ----------------------------------------------------------------------------- label transforms

HFLIP, VFLIP = PatchSymmetry(0, True), PatchSymmetry(2, True)  # mirror left-right; upside down
ROT90, ROT180 = PatchSymmetry(1, False), PatchSymmetry(2, False)


def _bar_angle(patch):
    """Long-axis angle of the bright bar from +u towards +v (image moments), in [0, π)."""
    m = cv2.moments((patch[..., 0] > 150).astype(np.uint8), binaryImage=True)
    return 0.5 * math.atan2(2 * m["mu11"], m["mu20"] - m["mu02"]) % math.pi


def _bar(theta, size=65):
    c = (size - 1) / 2  # the rotation centre of np.rot90 / fliplr
    return draw_bar(size, theta, 0.8 * size, 0.15 * size, (c, c), np.random.default_rng(0))


def test_closed_forms_of_the_bin_permutations():
    k = np.arange(N_ANGLE_BINS)
    np.testing.assert_array_equal(transform_grasp_bin(HFLIP, k), (18 - k) % 18)
    np.testing.assert_array_equal(transform_grasp_bin(VFLIP, k), (18 - k) % 18)
    np.testing.assert_array_equal(transform_grasp_bin(ROT180, k), k)
    for q in (1, 3):
        np.testing.assert_array_equal(transform_grasp_bin(PatchSymmetry(q, False), k), (k + 9) % 18)
    assert transform_grasp_bin(HFLIP, 0) == 0 and transform_grasp_bin(HFLIP, 9) == 9
    assert transform_grasp_bin(HFLIP, 3) == 15 and transform_grasp_bin(ROT90, 12) == 3
    assert isinstance(transform_grasp_bin(ROT90, 2), int)
    for g in GRASP_SYMMETRIES:  # a permutation of the 18 bins
        assert sorted(transform_grasp_bin(g, k).tolist()) == k.tolist()


def test_bins_follow_the_angle_at_the_bin_centres():
    theta = bin_to_angle(np.arange(N_ANGLE_BINS))
    for g in GRASP_SYMMETRIES:
        np.testing.assert_array_equal(angle_to_bin(transform_grasp_angle(g, theta)), transform_grasp_bin(g, np.arange(18)))
    assert math.isclose(transform_grasp_angle(HFLIP, math.radians(30)), math.radians(150))
    assert math.isclose(transform_grasp_angle(VFLIP, math.radians(30)), math.radians(150))


@pytest.mark.parametrize("g", GRASP_SYMMETRIES, ids=str)
def test_transformed_label_matches_the_transformed_bar(g):
    for k in range(0, N_ANGLE_BINS, 1):
        theta = float(bin_to_angle(k)) + math.radians(2.0)  # off-centre, well inside the bin
        patch = _bar(theta)
        assert angle_difference_rad(_bar_angle(patch), theta) < math.radians(1.5)
        turned = apply_to_patch(g, patch)
        seen = _bar_angle(turned)
        assert angle_difference_rad(seen, transform_grasp_angle(g, theta)) < math.radians(1.5), (g, k)
        assert angle_to_bin(seen) == transform_grasp_bin(g, k), (g, k)


def test_augment_grasp_sample_lists_the_eight_symmetries():
    out = augment_grasp_sample(_bar(0.3), 2)
    assert len(out) == 8 and out[0][0] == PatchSymmetry(0, False) and out[0][2] == 2
    assert {lb for _, _, lb in out} == {2, 16, 11, 7}  # k, -k, k+9, 9-k


def test_batch_augmentation_equals_the_per_sample_functions():
    g = torch.Generator().manual_seed(5)
    x = torch.rand(24, 3, 9, 9, generator=g)
    y = torch.stack([torch.randint(18, (24,), generator=g), torch.randint(2, (24,), generator=g)], 1).float()
    xa, ya = augment_grasp_batch(x, y, torch.Generator().manual_seed(0))
    which = torch.randint(8, (24,), generator=torch.Generator().manual_seed(0)).numpy()
    assert len(set(which.tolist())) == 8
    for i, w in enumerate(which):
        sym = GRASP_SYMMETRIES[w]
        np.testing.assert_array_equal(xa[i].permute(1, 2, 0).numpy(), apply_to_patch(sym, x[i].permute(1, 2, 0).numpy()))
        assert int(ya[i, 0]) == transform_grasp_bin(sym, int(y[i, 0])) and ya[i, 1] == y[i, 1]


# ----------------------------------------------------------------------------- loss and metrics


def test_the_loss_only_reaches_the_tried_bin():
    torch.manual_seed(0)
    out = torch.randn(6, 18, requires_grad=True)
    y = torch.tensor([[3, 1], [3, 0], [0, 1], [17, 0], [9, 1], [9, 1]], dtype=torch.float32)
    loss = grasp_loss()(out, y)
    loss.backward()
    tried = torch.zeros(6, 18, dtype=torch.bool)
    tried[torch.arange(6), y[:, 0].long()] = True
    assert torch.all(out.grad[~tried] == 0) and torch.all(out.grad[tried] != 0)
    # d/dz of the mean BCE: (sigmoid(z) - y) / N on the tried logit
    z = out.detach()[tried]
    torch.testing.assert_close(out.grad[tried], (torch.sigmoid(z) - y[:, 1]) / 6)
    want = torch.nn.functional.binary_cross_entropy_with_logits(z, y[:, 1])
    torch.testing.assert_close(loss.detach(), want)


def test_a_network_gets_no_gradient_through_the_untried_outputs():
    from binpick.models import build_model

    torch.manual_seed(0)
    model = build_model("grasp", input_size=64, conv_widths=[4, 8, 8, 8, 8], fc_widths=[16, 8], dropout=0.0)
    y = torch.tensor([[5, 1], [5, 0]], dtype=torch.float32)
    grasp_loss()(model(torch.rand(2, 3, 64, 64)), y).backward()
    head = model.classifier[-1]
    untried = [k for k in range(18) if k != 5]
    assert torch.all(head.weight.grad[untried] == 0) and torch.all(head.bias.grad[untried] == 0)
    assert torch.any(head.weight.grad[5] != 0)


def test_outcome_weights_weigh_successes():
    out = torch.zeros(4, 18)
    y = torch.tensor([[0, 1], [1, 0], [2, 0], [3, 0]], dtype=torch.float32)
    plain = grasp_loss()(out, y)
    weighted = grasp_loss([0.5, 2.0])(out, y)
    torch.testing.assert_close(weighted, plain * (2.0 + 3 * 0.5) / 4)


def test_auc_matches_counting_pairs_with_ties():
    rng = np.random.default_rng(0)
    s = rng.integers(0, 5, 40).astype(float)  # many ties
    t = rng.random(40) < 0.4
    pairs = [(1.0 if a > b else 0.5 if a == b else 0.0) for a in s[t] for b in s[~t]]
    assert math.isclose(binary_auc(s, t), float(np.mean(pairs)))
    assert binary_auc(s, np.ones(40, bool)) == 0.5


def test_metrics_of_perfect_and_of_inverted_predictions():
    y = torch.tensor([[k % 18, k % 2] for k in range(20)], dtype=torch.float32)
    out = torch.full((20, 18), -9.0)
    out[torch.arange(20), y[:, 0].long()] = torch.where(y[:, 1] > 0, 4.0, -4.0)
    m = grasp_metrics(out, y, TrainConfig())
    assert m["auc"] == 1 and m["accuracy"] == 1 and m["balanced_accuracy"] == 1 and m["success_rate"] == 0.5
    out[torch.arange(20), y[:, 0].long()] *= -1
    assert grasp_metrics(out, y, TrainConfig())["auc"] == 0


# ----------------------------------------------------------------------------- data


def _write(root, labels):
    for i, lb in enumerate(labels):
        write_png_atomic(root / "images" / f"{i:06d}.png", np.full((40, 40, 3), 9 * i, np.uint8))
        lb.setdefault("file", f"images/{i:06d}.png")
    (root / "labels.jsonl").write_text("".join(json.dumps(lb) + "\n" for lb in labels))
    write_json_atomic(root / "manifest.json", {"complete": True, "fingerprint": "g"})
    return read_index(root)


def test_labels_take_the_bin_or_the_angle_and_ignore_other_keys(tmp_path):
    index = _write(tmp_path, [
        {"angle_bin": 4, "success": 1, "theta_rad": float(bin_to_angle(4)), "gripper": "jaw", "force_n": 3.0},
        {"success": False, "theta_rad": math.radians(179.0)},  # bin 0
        {"angle_bin": 17, "success": 0, "theta_rad": 0.0},  # disagreeing angle: counted
        {"angle_bin": 9, "success": True},
    ])
    cfg = TrainConfig(input_size=(32, 32), class_weights="inverse")
    images, targets, extras = load_grasp(index, cfg, np.arange(4))
    assert images.shape == (4, 32, 32, 3) and images.dtype == np.uint8
    np.testing.assert_array_equal(targets, [[4, 1], [0, 0], [17, 0], [9, 1]])
    assert extras["train_successes"] == 2 and extras["bin_theta_mismatches"] == 1
    assert extras["outcome_weights"] == [1.0, 1.0]  # balanced already
    _, _, ex = load_grasp(index, cfg, np.array([0, 1, 2]))
    w_fail, w_ok = ex["outcome_weights"]
    assert math.isclose(2 * w_fail, 1 * w_ok, rel_tol=1e-5)  # "inverse": both outcomes weigh alike in total


@pytest.mark.parametrize("label, match", [({"angle_bin": 3, "success": 0.5}, "success"),
                                          ({"angle_bin": 18, "success": 1}, "angle_bin"),
                                          ({"success": 1}, "neither"),
                                          ({"success": 1, "theta_rad": "east"}, "theta_rad")])
def test_bad_labels_say_what_is_wrong(label, match):
    with pytest.raises(DatasetError, match=match):
        parse_grasp_label(label, 7)


def test_a_dataset_without_outcomes_is_refused(tmp_path):
    index = _write(tmp_path, [{"normal": [0, 0, 1]}, {"normal": [0, 0, 1]}])
    with pytest.raises(DatasetError, match="not a grasp dataset"):
        load_grasp(index, TrainConfig(input_size=(32, 32)), np.arange(2))


# ----------------------------------------------------------------------------- training


def test_default_config_of_the_grasp_kind():
    cfg = default_train_config("grasp")
    assert cfg.input_size == (96, 96) and cfg.class_weights == "none"


def test_train_grasp_through_the_cli(tmp_path):
    data = write_toy_grasp_dataset(tmp_path / "d", n=24, size=64)
    out = tmp_path / "m"
    r = CliRunner().invoke(app, ["train", "grasp", "--data", str(data), "--out", str(out), "--no-progress",
                                 "--set", "epochs=1", "--set", "batch_size=8", "--set", "threads=1",
                                 "--set", "input_size=64,64", "--set", "val_fraction=0.25",
                                 "--set", "class_weights=inverse"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["metric"] == "val_auc" and m["higher_is_better"] and 0 <= m["best"]["val_auc"] <= 1
    assert m["input_shape"] == [3, 64, 64] and len(m["extras"]["outcome_weights"]) == 2
    info = json.loads((out / "model.json").read_text())
    assert info["name"] == "grasp" and info["output"] == "binary_logits"


@pytest.fixture(scope="module")
def trained_bars(tmp_path_factory):
    """400 attempts on bars (success: jaws within 20° of perpendicular), 40 epochs at 64×64 (≈ 20 s)."""
    root = tmp_path_factory.mktemp("grasp")
    data = write_toy_grasp_dataset(root / "data", n=400, size=64, seed=0)
    cfg = TrainConfig(epochs=40, batch_size=32, lr=1e-3, threads=1, val_fraction=0.25, input_size=(64, 64))
    return data, root / "model", train_model("grasp", data, root / "model", cfg, progress=False)


def test_training_on_bars_beats_chance(trained_bars):
    _, _, m = trained_bars
    best = m["best"]
    majority = max(best["val_success_rate"], 1 - best["val_success_rate"])
    assert best["val_auc"] >= 0.72, best
    assert best["val_accuracy"] >= majority + 0.1, best


def test_the_trained_network_prefers_closing_the_jaws_across_the_bar(trained_bars):
    _, model_dir, _ = trained_bars
    pred = Predictor.load(model_dir, threads=1)
    rng = np.random.default_rng(1)
    phis = np.radians(np.arange(0.0, 180.0, 10.0) + 3.0)
    patches = np.stack([draw_bar(64, float(phi), 45, 10, (31.5, 31.5), rng) for phi in phis])
    p = score_patches(pred, patches)
    assert p.shape == (18, 18) and p.min() >= 0 and p.max() <= 1
    rows = np.arange(18)
    across, along = p[rows, angle_to_bin(phis + math.pi / 2)], p[rows, angle_to_bin(phis)]
    assert np.mean(across > along) >= 0.85, (across.round(2), along.round(2))
    # and through the whole run-time path: the mask of a bar in a larger image, patches inside it
    image = draw_bar(160, float(phis[0]), 45, 10, (80, 80), rng)
    mask = (image[..., 0] > 150).astype(np.uint8)
    choice = choose_grasp(image, mask, None, 50, np.random.default_rng(0), pred, patch_px=64, margin_px=2)
    assert mask[int(choice.uv_px[1]), int(choice.uv_px[0])] and 0 <= choice.score <= 1
