"""``binpick train``: runs on a tiny dataset; bad input gives a one-line error and exit code 2."""

import json
import subprocess
import sys

from typer.testing import CliRunner

from binpick.cli.main import app
from binpick.training.toy import write_toy_dataset


def test_train_locator_on_a_tiny_dataset(tmp_path):
    data = write_toy_dataset(tmp_path / "data", n=12, size=(64, 64))
    out = tmp_path / "model"
    r = CliRunner().invoke(app, ["train", "locator", "--data", str(data), "--out", str(out), "--no-progress",
                                 "--set", "epochs=1", "--set", "input_size=64,64", "--set", "batch_size=4",
                                 "--set", "threads=1"])
    assert r.exit_code == 0, r.output
    assert "best epoch 1/1" in r.output
    assert (out / "model.onnx").is_file()
    assert json.loads((out / "train_config.json").read_text())["config"]["input_size"] == [64, 64]


def test_unknown_setting_lists_the_valid_ones(tmp_path):
    r = CliRunner().invoke(app, ["train", "locator", "--data", str(tmp_path), "--out", str(tmp_path / "m"),
                                 "--set", "epoch=3"])
    assert r.exit_code == 2 and "epochs" in r.output


def test_missing_dataset_is_a_one_line_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "binpick.cli.main", "train", "segmenter", "--data",
                        str(tmp_path / "nowhere"), "--out", str(tmp_path / "m")],
                       capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "binpick synth" in lines[0], r.stderr
