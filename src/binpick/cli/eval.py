"""``binpick eval segmentation``: a trained U-Net scored on a labelled bin folder (seed 002's numbers)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import console, friendly_errors, results

eval_app = typer.Typer(help="Score a trained model on a labelled dataset.", no_args_is_help=True)


def _fmt(v: float | None, pct: bool = False) -> str:
    if v is None:
        return "n/a"
    return f"{100 * v:.1f} %" if pct else f"{v:.3f}"


@eval_app.command("segmentation")
@friendly_errors
def segmentation(
    model: Annotated[Path, typer.Option("--model", help="Model folder written by `binpick train unet`.")],
    data: Annotated[Path, typer.Option(
        "--data", help="Labelled dataset folder (`binpick bins capture` or `binpick bins import`), any image sizes.")],
    json_out: Annotated[Path | None, typer.Option("--json", help="Write every number to this JSON file.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a scoring setting, e.g. --set watershed.mode=per_class --set min_gt_area_px=100 "
                      "--set resize=letterbox --set mask_ap=false.")] = None,
    progress: Annotated[bool, typer.Option("--progress/--no-progress", help="Report progress on stderr.")] = True,
) -> None:
    """Mean IoU (foreground, per class), instance F1 (Table 2; class-aware and class-agnostic) with TP/FP/FN,
    COCO mask AP; images are scored at their own size."""
    from binpick.atomic_io import write_json_atomic
    from binpick.config_override import apply_overrides
    from binpick.training.segmentation_evaluation import SegmentationEvalConfig, evaluate_segmentation

    cfg = apply_overrides(SegmentationEvalConfig(), list(overrides or []))

    def show(i: int, n: int) -> None:
        if progress and (i % 10 == 0 or i == n):
            console.print(f"scored {i}/{n} images")

    r = evaluate_segmentation(model, data, cfg, progress=show)
    if json_out is not None:
        write_json_atomic(json_out, r)
    c, a = r["instances"], r["instances_agnostic"]
    ap = r["mask_ap"] or {}
    skipped = len(r["images_skipped"])
    results.print(
        f"{r['images_scored']} images scored ({skipped} skipped), {r['n_true_instances']} parts: "
        f"foreground IoU {_fmt(r['foreground_iou'])}, mean IoU {_fmt(r['mean_iou'])}; "
        f"instance F1 {_fmt(r['instance_f1'])} ({c['tp']} TP, {c['fp']} FP, {c['fn']} FN), "
        f"class-agnostic {_fmt(r['instance_f1_agnostic'])} ({a['tp']} TP, {a['fp']} FP, {a['fn']} FN); "
        f"mask AP {_fmt(ap.get('segm_ap'))}, AP50 {_fmt(ap.get('segm_ap50'))}"
        + (f" → {json_out}" if json_out is not None else ""))
    for name, why in r["images_skipped"].items():
        console.print(f"[yellow]skipped {name}: {why}")
