"""``binpick bins capture|import``: labelled overhead bin images for recipe ``unet-watershed`` (seed 002)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import PART_OPTION, PartOpt, console, ensure_offscreen_gl, friendly_errors, results

bins_app = typer.Typer(help="Labelled overhead RGB-D bin images: captured in the cell or imported from annotations.",
                       no_args_is_help=True)


@bins_app.command("capture")
@friendly_errors(capture="--set", options=PART_OPTION)
def capture(
    out: Annotated[Path, typer.Option("--out", help="Dataset folder (an interrupted run resumes).")],
    images: Annotated[int, typer.Option("--images", help="Bins to capture (seed 002: 74).")] = 74,
    part: PartOpt = None,
    seed: Annotated[int, typer.Option("--seed", help="Capture seed: same seed, same bins.")] = 0,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a capture setting, e.g. --set n_parts=10,20 --set border_px=3.")] = None,
) -> None:
    """Drop parts into seeded bins, capture the overhead RGB-D crop and label it from the cell's instances."""
    ensure_offscreen_gl()
    from binpick.cell.sim.config import SimCellConfig
    from binpick.collect.bin_captures import BinCaptureConfig, capture_bins
    from binpick.config_override import apply_overrides
    from binpick.wiring.sim import sim_workcell

    cfg = apply_overrides(BinCaptureConfig(n_images=images, seed=seed), list(overrides or []))
    cell_cfg = SimCellConfig(parts=tuple(part or ("cuboid", "octagonal_prism")))
    capture_bins(out, sim_workcell(cell_cfg), cfg, lambda m: console.print(f"[cyan]{m}"),
                 progress=lambda i, n: console.print(f"captured {i}/{n}") if i % 10 == 0 or i == n else None)
    results.print(f"{images} bins → {out}; train with `binpick train unet --data {out} --out MODEL`")


@bins_app.command("import")
@friendly_errors(options={("annotations", "classes"): "--classes", ("annotations", "border_frac"): "--border-frac"})
def import_(
    images: Annotated[Path, typer.Option("--images", help="Folder of the annotated RGB images.")],
    annotations: Annotated[Path, typer.Option(
        "--annotations", help="A COCO JSON file, or a folder of LabelMe JSON files (one per image).")],
    out: Annotated[Path, typer.Option("--out", help="Dataset folder to write.")],
    classes: Annotated[str, typer.Option("--classes", help="Object class names in label order, comma-separated.")]
    = "cuboid,octagonal_prism",
    border_px: Annotated[int, typer.Option("--border-px", help="Width of the border band (px).")] = 4,
    border_frac: Annotated[float | None, typer.Option(
        "--border-frac", help="Width of the border band as a share of each image's longer side, e.g. 0.012 "
                              "(images of mixed sizes; replaces --border-px).")] = None,
) -> None:
    """Polygon annotations → the same surface/border masks the cell's captures have (images of any sizes)."""
    from binpick.synth.annotation_dataset import import_annotations

    report = import_annotations(images, annotations, out, tuple(c.strip() for c in classes.split(",") if c.strip()),
                                border_px, border_frac)
    results.print(f"{report['n_samples']} annotated images → {out} (skipped {report['skipped']}); "
                  f"train with `binpick train unet --data {out} --out MODEL`")
