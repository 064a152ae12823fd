"""Markdown (ours beside the paper's) and a small HTML page for ``bench unet-watershed``."""

from __future__ import annotations

from pathlib import Path

from binpick.bench.report_html import bars_svg, fmt_num, fmt_pct, write_bench_page
from binpick.bench.stop_detection import stop_markdown

__all__ = ["markdown_tables", "write_bench_report"]


def _pct(x) -> str:
    return fmt_pct(x, 1)


def _num(x, fmt: str = "{:.3f}") -> str:
    return fmt_num(x, fmt)


def markdown_tables(res: dict) -> str:
    paper, t, p = res["paper"], res["training"], res["picks"]
    out = ["## Seed 002 in the cell: ours / paper", "", "| measure | ours | paper |", "|---|---|---|",
           f"| training images (train + val) | {t['n_train']} + {t['n_val']} | 74 (90/5/5 split) |",
           f"| U-Net input, parameters | {t['input_shape'][2]}×{t['input_shape'][1]}, {t['params']:,} | "
           f"{paper['input']}, {paper['params']:,} |",
           f"| epochs, training time | {t['epochs_run']}, {t['train_seconds'] / 60:.1f} min (2-core CPU) | "
           f"{paper['epochs']}, – (GPU) |",
           f"| validation mean IoU | {_pct(res['miou_val'])} | {_pct(paper['miou_val'])} |",
           f"| test mean IoU ({len(res['test']['images'])} held-out bins) | {_pct(res['miou_test'])} | – |",
           f"| instance F1 (Table 2) | {_num(res['instance_f1'])} | {_num(paper['instance_f1'], '{:.2f}')} |",
           f"| pick-point error (mm) | {_num(res['pick_point_error_mm'], '{:.2f}')} | – |",
           f"| pick success ({p['attempts']} attempts) | {_pct(res['success_rate'])} | – |",
           f"| sorting accuracy | {_pct(res['class_accuracy'])} | – |",
           f"| time per pick (s, wall / simulated) | {_num(p['wall_s_per_pick'], '{:.1f}')} / "
           f"{_num(p['sim_s_per_pick'], '{:.1f}')} | – |",
           "", "## Training images vs accuracy (held-out bins)", "",
           "| images | test mean IoU | instance F1 | val mean IoU | epochs |", "|---|---|---|---|---|"]
    for n, r in res["by_train_size"].items():
        out.append(f"| {n} | {_pct(r['miou'])} | {_num(r['instance_f1'])} | {_pct(r['miou_val'])} | {r['epochs']} |")
    out += ["", "## Table 2 rows (held-out bins)", "", "| image | TP | FP | FN | F1 |", "|---|---|---|---|---|"]
    out += [f"| {r['file']} | {r['tp']} | {r['fp']} | {r['fn']} | {r['f1']:.2f} |" for r in res["test"]["images"]]
    if p.get("failure_reasons"):
        out += ["", "Failed picks: " + ", ".join(f"{k} {v}" for k, v in p["failure_reasons"].items())]
    out += stop_markdown(res.get("stop_reasons"))
    return "\n".join(out) + "\n"


def write_bench_report(res: dict, out_dir: Path) -> tuple[Path, Path]:
    """``unet_watershed.md`` and ``unet_watershed.html`` (tables + plots) under ``out_dir``."""
    md_path, html_path = out_dir / "unet_watershed.md", out_dir / "unet_watershed.html"
    sizes = res["by_train_size"]
    plots = [bars_svg({n: r["miou"] for n, r in sizes.items()}, "test mean IoU vs training images"),
             bars_svg({n: r["instance_f1"] for n, r in sizes.items()}, "instance F1 vs training images"),
             bars_svg({"success": res["success_rate"], "sorting": res["class_accuracy"]}, "picking")]
    write_bench_page(markdown_tables(res), plots, md_path, html_path, "bench unet-watershed")
    return md_path, html_path
