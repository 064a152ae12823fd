"""The shared training loop on a tiny dataset: outputs, resume, early stopping, best weights, plug-in tasks."""

import dataclasses
import json

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from binpick.errors import ConfigError, DatasetError, StepHint
from binpick.models import Predictor, load_model
from binpick.training import (
    TASKS,
    TrainConfig,
    default_train_config,
    load_checkpoint,
    train_model,
)
from binpick.training import trainer as trainer_mod
from binpick.training.data import read_index, split_indices
from binpick.recipes.two_level import operating_threshold
from binpick.training.tasks import FOREGROUND_THRESHOLDS
from binpick.training.toy import write_toy_dataset

FAST = {"batch_size": 8, "lr": 1e-2, "threads": 1, "val_fraction": 0.25}


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    return write_toy_dataset(tmp_path_factory.mktemp("toy"), n=24, size=(64, 64))


def _locator_cfg(**kw):
    return TrainConfig(**{**FAST, "epochs": 2, "input_size": (64, 64), **kw})


def test_locator_run_writes_every_output(toy, tmp_path):
    m = train_model("locator", toy, tmp_path, _locator_cfg(), progress=False)
    for f in ("model.safetensors", "model.json", "model.onnx", "checkpoint.pt", "history.json",
              "train_config.json", "metrics.json"):
        assert (tmp_path / f).is_file(), f
    hist = json.loads((tmp_path / "history.json").read_text())
    assert [r["epoch"] for r in hist] == [1, 2]
    assert {"train_loss", "val_loss", "val_px_error", "val_mae_norm", "lr"} <= set(hist[0])
    assert m["epochs_run"] == 2 and m["n_train"] + m["n_val"] == 24 and m["metric"] == "val_px_error"
    assert json.loads((tmp_path / "metrics.json").read_text())["best_epoch"] == m["best_epoch"]
    cfg = json.loads((tmp_path / "train_config.json").read_text())
    assert TrainConfig.from_dict(cfg["config"]) == _locator_cfg()
    ckpt = load_checkpoint(tmp_path / "checkpoint.pt")  # weights_only=True: plain types and tensors only
    assert ckpt["epoch"] == 2 and ckpt["finished"]
    pred = Predictor.load(tmp_path)
    out = pred(pred.prepare(np.zeros((64, 64, 3), np.uint8)))
    assert out.shape == (1, 2) and ((out >= 0) & (out <= 1)).all()


def test_segmenter_run(tmp_path):
    data = write_toy_dataset(tmp_path / "seg", n=16, size=(48, 32))
    cfg = TrainConfig(**{**FAST, "epochs": 2, "input_size": (24, 16)})
    m = train_model("segmenter", data, tmp_path / "model", cfg, progress=False)
    assert 0 <= m["best"]["val_foreground_iou"] <= 1 and 0 <= m["best"]["val_foreground_f1"] <= 1
    assert m["best"]["val_threshold"] in FOREGROUND_THRESHOLDS  # the operating cut, chosen on validation
    assert 0.5 <= m["extras"]["alpha"] <= 1  # eq (18)
    assert operating_threshold(tmp_path / "model") == m["best"]["val_threshold"]
    probs = Predictor.load(tmp_path / "model")(np.zeros((1, 3, 16, 24), np.float32))
    assert probs.shape == (1, 2, 16, 24)


def test_resume_continues_from_the_saved_epoch(toy, tmp_path, monkeypatch):
    cfg = _locator_cfg(epochs=3)
    straight = train_model("locator", toy, tmp_path / "a", cfg, progress=False)

    real_save = trainer_mod.save_checkpoint

    def save_then_die(path, state):
        real_save(path, state)
        if state["epoch"] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(trainer_mod, "save_checkpoint", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_model("locator", toy, tmp_path / "b", cfg, progress=False)
    monkeypatch.setattr(trainer_mod, "save_checkpoint", real_save)
    assert load_checkpoint(tmp_path / "b" / "checkpoint.pt")["epoch"] == 2

    epochs_run = []
    real_epoch = trainer_mod._Run._train_epoch
    monkeypatch.setattr(trainer_mod._Run, "_train_epoch",
                        lambda self, *a: epochs_run.append(a[5]) or real_epoch(self, *a))
    resumed = train_model("locator", toy, tmp_path / "b", cfg, progress=False)
    assert epochs_run == [2]  # only the third epoch (0-based 2) ran again
    assert resumed["epochs_run"] == 3
    a, b = load_file(tmp_path / "a" / "model.safetensors"), load_file(tmp_path / "b" / "model.safetensors")
    for k in a:  # seeded batch order: the resumed run is the straight run
        torch.testing.assert_close(a[k], b[k], rtol=1e-5, atol=1e-6)
    assert resumed["best"] == pytest.approx(straight["best"], rel=1e-4)


def test_resume_refuses_other_settings(toy, tmp_path):
    train_model("locator", toy, tmp_path, _locator_cfg(epochs=1), progress=False)
    with pytest.raises(ConfigError, match="lr"):
        train_model("locator", toy, tmp_path, _locator_cfg(epochs=1, lr=0.5), progress=False)


def _constant_metric_task(monkeypatch):
    """A plug-in task: the locator whose metric never improves after epoch 1."""
    spec = dataclasses.replace(TASKS["locator"], kind="flat", metric="const",
                               metrics=lambda pred, target, cfg: {"const": 1.0})
    monkeypatch.setitem(TASKS, "flat", spec)


def test_early_stopping_and_best_weights_kept(toy, tmp_path, monkeypatch):
    _constant_metric_task(monkeypatch)
    m = train_model("flat", toy, tmp_path, _locator_cfg(epochs=10, patience=2), progress=False)
    assert m["epochs_run"] == 3 and "early stop" in m["stopped"] and m["best_epoch"] == 1
    ckpt = load_checkpoint(tmp_path / "checkpoint.pt")
    saved = load_file(tmp_path / "model.safetensors")
    for k, v in saved.items():  # the weights written are epoch 1's, not the last epoch's
        assert torch.equal(v, ckpt["best_state"][k].contiguous())
    assert any(not torch.equal(saved[k], ckpt["model"][k].contiguous()) for k in saved)
    assert isinstance(load_model(tmp_path), torch.nn.Module)


def test_missing_dataset_names_the_fix(tmp_path):
    with pytest.raises(DatasetError, match="synthesise it there from a photo folder") as e:
        train_model("locator", tmp_path / "nowhere", tmp_path / "m", _locator_cfg(), progress=False)
    assert e.value.hint == StepHint("synthesise", (("out", str(tmp_path / "nowhere")),))


def test_split_is_deterministic_and_disjoint():
    a, b = split_indices(50, 0.2, 3)
    assert len(b) == 10 and not set(a) & set(b) and len(a) + len(b) == 50
    assert all((x == y).all() for x, y in zip(split_indices(50, 0.2, 3), (a, b)))


def test_defaults_and_config_round_trip():
    for kind in ("locator", "segmenter"):
        cfg = default_train_config(kind)
        assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert default_train_config("segmenter").input_size[0] % 8 == 0
    with pytest.raises(ConfigError):
        TrainConfig(val_fraction=1.5)


def test_read_index_of_toy(toy):
    assert len(read_index(toy).labels) == 24 and read_index(toy, max_samples=5).labels[4]["index"] == 4
