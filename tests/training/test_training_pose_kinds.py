"""Seed 001's kinds in the shared trainer: CLI smoke runs, the augment hook against the patch symmetries, metrics,
evaluation on a held-out dataset."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from binpick.atomic_io import write_json_atomic, write_png_atomic
from binpick.cli.main import app
from binpick.errors import DatasetError
from binpick.geometry.camera import CameraIntrinsics
from binpick.models import Predictor
from binpick.perception.occlusion_pairs import OCCLUSION_LABELS
from binpick.perception.pose_estimate import position_target
from binpick.perception.pose_labels import position_coefficients
from binpick.perception.pose_symmetries import (
    OCCLUSION_SYMMETRIES,
    SYMMETRIES,
    apply_to_patch,
    transform_normal,
    transform_occlusion_label,
    transform_position,
)
from binpick.training import TASKS, TrainConfig, train_model
from binpick.training.pose_evaluation import evaluate_occlusion_model, evaluate_pose_models
from binpick.training.pose_tasks import (
    augment_normal_batch,
    augment_occlusion_batch,
    augment_position_batch,
    position_metrics,
)

INTR = CameraIntrinsics(640, 480, 514.7, 514.7, 319.5, 239.5, (-0.1, 0.03, 0.0, 0.0, 0.0))


def _pose_dataset(root, n=12, seed=0):
    """A tiny pose dataset in the capture's format: random patches, consistent labels."""
    rng = np.random.default_rng(seed)
    labels = []
    for i in range(n):
        s = float(rng.integers(60, 160))
        box = [float(rng.integers(0, 400)), float(rng.integers(0, 300)), s, s]
        uv = np.array([box[0] - 0.5 + rng.uniform(0.3, 0.7) * s, box[1] - 0.5 + rng.uniform(0.3, 0.7) * s])
        from binpick.geometry.camera import pixels_to_rays

        p = pixels_to_rays(uv[None], INTR)[0] * rng.uniform(0.25, 0.6)
        n_ = rng.normal(size=3)
        n_[2] = -abs(n_[2]) - 2
        n_ /= np.linalg.norm(n_)
        write_png_atomic(root / "images" / f"{i:06d}.png", rng.integers(0, 255, (64, 64, 3), dtype=np.uint8))
        labels.append({"file": f"images/{i:06d}.png", "normal": n_.tolist(),
                       "position": position_coefficients(p, INTR, box).tolist(), "box_px": box,
                       "p_camera_m": p.tolist(), "T_base_camera": np.eye(4).tolist(),
                       "intrinsics": {"width": 640, "height": 480, "fx": INTR.fx, "fy": INTR.fy, "cx": INTR.cx,
                                      "cy": INTR.cy, "dist": list(INTR.dist)}})
    (root / "labels.jsonl").write_text("".join(json.dumps(lb) + "\n" for lb in labels))
    write_json_atomic(root / "manifest.json", {"complete": True, "fingerprint": f"pose{seed}", "kind": "pose"})
    return root


def _occlusion_dataset(root, n=12):
    rng = np.random.default_rng(1)
    lines = []
    for i in range(n):
        write_png_atomic(root / "images" / f"{i:06d}.png", rng.integers(0, 255, (32, 32, 3), dtype=np.uint8))
        label = OCCLUSION_LABELS[i % 3]
        lines.append(json.dumps({"file": f"images/{i:06d}.png", "occlusion": label, "class": i % 3}) + "\n")
    (root / "labels.jsonl").write_text("".join(lines))
    write_json_atomic(root / "manifest.json", {"complete": True, "fingerprint": "occ", "kind": "occlusion"})
    return root


@pytest.fixture(scope="module")
def pose_data(tmp_path_factory):
    return _pose_dataset(tmp_path_factory.mktemp("pose"))


FAST = ["--no-progress", "--set", "epochs=1", "--set", "batch_size=4", "--set", "threads=1",
        "--set", "val_fraction=0.25"]


@pytest.mark.parametrize("kind", ["normal", "position"])
def test_train_pose_kind_through_the_cli(kind, pose_data, tmp_path):
    out = tmp_path / kind
    r = CliRunner().invoke(app, ["train", kind, "--data", str(pose_data), "--out", str(out), *FAST])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    key = "val_angle_deg" if kind == "normal" else "val_position_mm"
    assert m["metric"] == key and np.isfinite(m["best"][key]) and m["input_shape"] == [3, 64, 64]
    pred = Predictor.load(out)
    assert pred(pred.prepare(np.zeros((64, 64, 3), np.uint8))).shape == (1, 3)
    if kind == "position":  # the output affine is in the saved model: raw outputs are near the label mean
        info = json.loads((out / "model.json").read_text())
        assert info["kwargs"]["out_offset"] == m["extras"]["out_offset"]


def test_trained_pose_models_evaluate_in_degrees_and_millimetres(pose_data, tmp_path):
    cfg = TrainConfig(epochs=1, batch_size=4, threads=1, val_fraction=0.25, input_size=(64, 64), lr=1e-3)
    train_model("normal", pose_data, tmp_path / "n", cfg, progress=False)
    train_model("position", pose_data, tmp_path / "p", cfg, progress=False)
    r = evaluate_pose_models(tmp_path / "n", tmp_path / "p", pose_data)
    assert r["n"] == 12 and 0 <= r["normal"]["mean_deg"] <= 180 and r["position"]["mean_mm"] >= 0
    np.testing.assert_allclose(r["base_frame"]["normal_mean_deg"], r["normal"]["mean_deg"], atol=1e-6)
    np.testing.assert_allclose(r["base_frame"]["position_mean_mm"], r["position"]["mean_mm"], atol=1e-6)


def test_train_occlusion_through_the_cli(tmp_path):
    data = _occlusion_dataset(tmp_path / "occ")
    out = tmp_path / "m"
    r = CliRunner().invoke(app, ["train", "occlusion", "--data", str(data), "--out", str(out), *FAST])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["metric"] == "val_accuracy" and 0 <= m["best"]["val_accuracy"] <= 1 and m["higher_is_better"]
    probs = Predictor.load(out)(np.zeros((2, 3, 32, 32), np.float32))
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-5)
    ev = evaluate_occlusion_model(out, data)
    assert ev["n"] == 12 and np.sum(ev["confusion"]) == 12


def test_a_pose_kind_refuses_a_dataset_without_its_labels(tmp_path):
    data = _occlusion_dataset(tmp_path / "occ")
    with pytest.raises(DatasetError, match="not a pose dataset"):
        train_model("normal", data, tmp_path / "m", TrainConfig(epochs=1, input_size=(64, 64)), progress=False)


def _batch(n=16, size=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(n, 3, size, size, generator=g)


def _drawn(n, choices, seed):
    return torch.randint(choices, (n,), generator=torch.Generator().manual_seed(seed)).numpy()


def test_normal_augmentation_equals_the_symmetries_per_sample():
    x = _batch()
    y = torch.nn.functional.normalize(torch.randn(16, 3, generator=torch.Generator().manual_seed(3)), dim=1)
    xa, ya = augment_normal_batch(x, y, torch.Generator().manual_seed(7))
    which = _drawn(16, 8, 7)
    assert len(set(which.tolist())) > 4
    for i, k in enumerate(which):
        g = SYMMETRIES[k]
        want = apply_to_patch(g, x[i].permute(1, 2, 0).numpy())
        np.testing.assert_array_equal(xa[i].permute(1, 2, 0).numpy(), want)
        np.testing.assert_allclose(ya[i].numpy(), transform_normal(g, y[i].numpy()), atol=1e-6)


def test_position_augmentation_equals_the_symmetries_per_sample():
    x = _batch()
    rng = np.random.default_rng(4)
    side = 120.0
    coeff = np.column_stack([rng.uniform(30, 60, 16), rng.uniform(0, side, 16), rng.uniform(0, side, 16)])
    box = [10.0, 20.0, side, side]
    target = np.stack([position_target(c, box) for c in coeff])
    extra = rng.normal(size=(16, 13))  # the geometry columns ride along unchanged
    y = torch.from_numpy(np.hstack([target, extra]).astype(np.float32))
    xa, ya = augment_position_batch(x, y, torch.Generator().manual_seed(9))
    which = _drawn(16, 8, 9)
    for i, k in enumerate(which):
        g = SYMMETRIES[k]
        np.testing.assert_array_equal(xa[i].permute(1, 2, 0).numpy(), apply_to_patch(g, x[i].permute(1, 2, 0).numpy()))
        want = position_target(transform_position(g, coeff[i], side), box)
        np.testing.assert_allclose(ya[i, :3].numpy(), want, rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(ya[i, 3:].numpy(), y[i, 3:].numpy())


def test_occlusion_augmentation_equals_the_symmetries_per_sample():
    x = _batch(12)
    y = torch.tensor([0, 1, 2] * 4)
    xa, ya = augment_occlusion_batch(x, y, torch.Generator().manual_seed(2))
    which = _drawn(12, 4, 2)
    assert len(set(which.tolist())) == 4
    for i, k in enumerate(which):
        g = OCCLUSION_SYMMETRIES[k]
        np.testing.assert_array_equal(xa[i].permute(1, 2, 0).numpy(), apply_to_patch(g, x[i].permute(1, 2, 0).numpy()))
        assert OCCLUSION_LABELS[int(ya[i])] == transform_occlusion_label(g, OCCLUSION_LABELS[int(y[i])])


def test_the_trainer_applies_the_augment_hook_only_when_augmenting(pose_data, tmp_path, monkeypatch):
    calls = []

    def spy(x, y, gen):
        calls.append((tuple(x.shape), tuple(y.shape)))
        return augment_normal_batch(x, y, gen)

    monkeypatch.setitem(TASKS, "normal", dataclasses.replace(TASKS["normal"], augment_batch=spy))
    cfg = TrainConfig(epochs=1, batch_size=4, threads=1, val_fraction=0.25, input_size=(64, 64))
    train_model("normal", pose_data, tmp_path / "a", cfg, progress=False)
    assert calls and all(c[0][1:] == (3, 64, 64) and c[1][1] == 3 for c in calls) and len(calls) == 3  # 9 / 4
    calls.clear()
    train_model("normal", pose_data, tmp_path / "b", dataclasses.replace(cfg, augment=False), progress=False)
    assert not calls


def test_position_metric_is_zero_for_the_truth_and_scales_with_depth(pose_data):
    from binpick.training.data import read_index
    from binpick.training.pose_tasks import load_position

    index = read_index(pose_data)
    _, targets, _ = load_position(index, TrainConfig(input_size=(64, 64)), np.arange(12))
    t = torch.from_numpy(targets)
    assert position_metrics(t[:, :3].clone(), t, TrainConfig())["position_mm"] < 1e-3
    pred = t[:, :3].clone()
    pred[:, 0] *= 1.01  # k_d 1 % too large: the part is 1 % farther along its ray
    m = position_metrics(pred, t, TrainConfig())
    depths = np.array([lb["p_camera_m"][2] for lb in index.labels]) * 1e3
    np.testing.assert_allclose(m["depth_mm"], 0.01 * depths.mean(), rtol=1e-3)
