"""Crash safety: onboarding (in-cell capture and training), synthesis and training are each killed with
SIGKILL at 5 random points, then restarted; every restarted run ends with the same artefacts, by content
hash, as an uninterrupted run. A truncated or corrupted cache entry is detected and rebuilt, never loaded.

Compared: every file the run leaves, except its run records (timings and absolute paths, which differ
between any two runs): ``manifest.json`` (build times), ``checkpoint.pt``, ``history.json``,
``metrics.json`` and ``train_config.json`` of a model, ``report.json`` of a dataset."""

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

RUN_RECORDS = {"manifest.json", "checkpoint.pt", "history.json", "metrics.json", "train_config.json", "report.json"}
KILLS = 5


def artefact_hashes(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file() and p.name not in RUN_RECORDS
            and not p.name.endswith(".tmp")}


def binpick(*args) -> list[str]:
    return [sys.executable, "-m", "binpick.cli.main", *[str(a) for a in args]]


def env_with(cache: Path) -> dict:
    return {**os.environ, "BINPICK_CACHE": str(cache), "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl",
            "OMP_NUM_THREADS": "1"}


def run_to_end(cmd, env) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return time.perf_counter() - t0


def killed_then_resumed(cmd_for, reference: dict[str, str], duration_s: float, tmp: Path, seed: int) -> list[float]:
    """For each of KILLS random moments: a fresh run killed then (SIGKILL), restarted to the end, compared
    with ``reference``; returns the moments at which the processes were killed."""
    import shutil

    rng = np.random.default_rng(seed)
    killed = []
    for i in range(KILLS):
        out = tmp / f"kill{i}"
        cmd, env, root = cmd_for(out)
        at = float(rng.uniform(0.2, 0.9) * duration_s)
        # a run that ends before its moment (the machine is faster now than for the reference) is done again
        # from nothing and killed earlier
        while True:
            p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                 start_new_session=True)
            try:
                p.wait(timeout=at)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
                killed.append(round(at, 2))
                break
            shutil.rmtree(out, ignore_errors=True)
            shutil.rmtree(root, ignore_errors=True)
            at *= 0.6
        run_to_end(cmd, env)
        got = artefact_hashes(root)
        assert got == reference, (f"killed at {at:.1f} s: differs in "
                                  f"{sorted(k for k in set(got) | set(reference) if got.get(k) != reference.get(k))[:5]}")
    assert len(killed) == KILLS
    return killed


ONBOARD = ["onboard", "--recipe", "unet-watershed", "--part", "cube", "--set", "cameras.models=truth",
           "--set", "onboarding.capture.n_images=6", "--set", "onboarding.train.epochs=4",
           "--set", "onboarding.train.input_size=64,48", "--set", "onboarding.train.threads=1"]


@pytest.fixture(scope="module")
def onboarded(tmp_path_factory):
    """The uninterrupted onboarding: its cache, artefact hashes and duration."""
    cache = tmp_path_factory.mktemp("ref") / "cache"
    duration = run_to_end(binpick(*ONBOARD), env_with(cache))
    return cache, artefact_hashes(cache), duration


def test_onboarding_killed_at_random_points_resumes_to_the_same_artefacts(onboarded, tmp_path):
    _cache, reference, duration = onboarded
    assert any(k.endswith("model.safetensors") for k in reference) and any("captures" in k for k in reference)
    killed_then_resumed(lambda out: (binpick(*ONBOARD), env_with(out), out), reference, duration, tmp_path, 1)


def test_training_killed_at_random_points_resumes_to_the_same_weights(onboarded, tmp_path):
    cache, _ref, _d = onboarded
    data = next(cache.glob("unet-watershed/unet-*/captures"))

    def cmd_for(out):
        return (binpick("train", "unet", "--data", data, "--out", out, "--no-progress", "--set", "epochs=8",
                        "--set", "input_size=64,48", "--set", "threads=1", "--set", "batch_size=2"),
                env_with(tmp_path / "cache"), out)

    cmd, env, out = cmd_for(tmp_path / "reference")
    duration = run_to_end(cmd, env)
    reference = artefact_hashes(out)
    assert "model.safetensors" in reference
    killed_then_resumed(cmd_for, reference, duration, tmp_path, 2)


def test_synthesis_killed_at_random_points_resumes_to_the_same_dataset(tmp_path):
    from binpick.cell.sim.photo_config import PhotoSessionConfig
    from binpick.cell.sim.photo_session import shoot_photos

    photos = tmp_path / "photos"
    shoot_photos(photos, PhotoSessionConfig(lights=("strong",), parts=("cube",), board_views=3, backgrounds=1,
                                            part_poses=1, interferent_parts=0, clutter=0))

    def cmd_for(out):
        return (binpick("synth", "--photos", photos, "--out", out, "--no-distortion", "--variant", "A",
                        "--samples", "1500"), env_with(tmp_path / "cache"), out)

    cmd, env, out = cmd_for(tmp_path / "reference")
    duration = run_to_end(cmd, env)
    reference = artefact_hashes(out)
    assert sum(k.endswith(".png") for k in reference) >= 1000
    killed_then_resumed(cmd_for, reference, duration, tmp_path, 3)


def test_a_corrupted_cache_entry_is_rebuilt_not_loaded(onboarded, tmp_path):
    import shutil

    cache, reference, _d = onboarded
    copy = tmp_path / "cache"
    shutil.copytree(cache, copy)
    weights = next(copy.glob("unet-watershed/unet-*/model/model.safetensors"))
    weights.write_bytes(weights.read_bytes()[: len(weights.read_bytes()) // 2])  # truncated
    r = subprocess.run(binpick(*ONBOARD), env=env_with(copy), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "rebuild" in (r.stdout + r.stderr).lower() or "corrupt" in (r.stdout + r.stderr).lower()
    assert artefact_hashes(copy) == reference
