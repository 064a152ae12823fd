"""``binpick train KIND``: train a recipe network on its dataset (one loop for every kind)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import friendly_errors, results


@friendly_errors(training="--set")
def train(
    kind: Annotated[str, typer.Argument(help="Model kind: locator (CFN, level-1 data), segmenter (U-Net, level 2), unet (5-class, "
                                                  "`binpick bins`), normal, position, occlusion (seed 001), grasp (seed 003).")],
    data: Annotated[Path, typer.Option("--data", help="Dataset folder from `binpick synth`.")],
    out: Annotated[Path, typer.Option("--out", help="Model folder (an interrupted run resumes).")],
    overrides: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a training setting, e.g. --set epochs=30 --set input_size=128,96."),
    ] = None,
    progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Show a live progress bar.")] = True,
) -> None:
    """Train with the shared loop (Adam, validation split, early stopping, resume); writes weights, ONNX, metrics."""
    from binpick.config_override import apply_overrides
    from binpick.training import default_train_config, train_model

    config = apply_overrides(default_train_config(kind), list(overrides or []))
    try:
        m = train_model(kind, data, out, config, progress=progress)
    except KeyboardInterrupt:
        print(f"interrupted: rerun the same command to resume from {out / 'checkpoint.pt'}", flush=True)
        raise typer.Exit(code=130) from None
    best = ", ".join(f"{k[4:]} {v:.4g}" for k, v in m["best"].items())
    results.print(f"{kind}: best epoch {m['best_epoch']}/{m['epochs_run']} ({m['stopped']}), {best}; "
                  f"{m['train_seconds']:.0f} s → {out}")
