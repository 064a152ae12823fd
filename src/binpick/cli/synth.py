"""``binpick synth`` and ``binpick export coco``: training data from a few photos."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import SeedOpt, console, friendly_errors, results
from binpick.errors import CalibrationError

export_app = typer.Typer(help="Export datasets for other tools.", no_args_is_help=True)


@friendly_errors(options={("synthesis", "no_distortion"): "--no-distortion", ("synthesis", "samples"): "--samples"})
def synth(
    photos: Annotated[Path, typer.Option("--photos", help="Photo folder (from `binpick photos` or your camera).")],
    out: Annotated[Path, typer.Option("--out", help="Dataset folder (an interrupted run resumes).")],
    level: Annotated[int, typer.Option("--level", help="1: overhead coordinate series; 2: wrist mask series.")] = 1,
    calibration: Annotated[
        Path | None, typer.Option("--calibration", help="Camera YAML from `binpick calibrate camera` (k1, k2 → μ).")
    ] = None,
    no_distortion: Annotated[bool, typer.Option("--no-distortion", help="μ = 1: synthesise without a calibration.")]
    = False,
    seed: SeedOpt = 0,
    workers: Annotated[int, typer.Option("--workers", help="Processes (output does not depend on it).")] = 0,
    variant: Annotated[
        str, typer.Option("--variant", help="Seed 000 dataset: A one strong-light background, B one weak-light, "
                                            "C eight under varied light, D as C plus interferents and stains.")
    ] = "D",
    samples: Annotated[int | None, typer.Option("--samples", help="This many images, drawn over every background, "
                                                                  "part and pose (default: the paper's 2,400 for "
                                                                  "level 1, 600 for level 2); more on request, up "
                                                                  "to every combination.")]
    = None,
) -> None:
    """Cut-and-paste synthesis (seed 000 eq 1–12): series 1 (256×256, (m, n) labels) or series 2 (masks)."""
    from binpick.calibration import load_intrinsics
    from binpick.errors import ConfigError
    from binpick.synth.from_photos import PAPER_SAMPLES, synthesize_from_photos
    from binpick.synth.variants import get_variant

    v = get_variant(variant)  # an unknown name fails before any work
    if calibration is None and not no_distortion:
        raise CalibrationError("no calibration given: pass --calibration cam.yaml (from `binpick calibrate camera`) "
                               "or --no-distortion to synthesise with μ = 1")
    camera = load_intrinsics(calibration) if calibration is not None else None
    if samples is not None and samples < 1:
        raise ConfigError(f"--samples {samples} must be at least 1")
    samples = PAPER_SAMPLES.get(level, samples) if samples is None else samples
    report, inputs = synthesize_from_photos(
        photos, out, level, camera, v.name, seed, n_samples=samples, workers=workers or None,
        say=lambda w: console.print(w if w.startswith("writing") else f"[yellow]{w}[/yellow]", highlight=False))
    results.print(f"level {level}, variant {v.name}: {report.n_samples} samples ({report.n_rendered} rendered, "
                  f"{report.n_reused} resumed) from {len(inputs.backgrounds)} backgrounds, {len(inputs.parts)} parts "
                  f"and {len(inputs.interferents)} interferents in {report.seconds:.1f} s → {out}")


@export_app.command("coco")
@friendly_errors
def coco(
    dataset: Annotated[Path, typer.Argument(help="Dataset folder written by `binpick synth`.")],
    out: Annotated[Path | None, typer.Option("--out", help="COCO JSON (default DATASET/coco.json).")] = None,
) -> None:
    """COCO instance JSON with RLE masks (pycocotools) for use with other tools."""
    from binpick.synth import export_coco

    out = out or dataset / "coco.json"
    d = export_coco(dataset, out)
    results.print(f"{d['images']} images, {d['annotations']} instances, {d['categories']} classes → {out}")
