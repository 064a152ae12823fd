"""Markdown (ours beside the paper's) and a small HTML page for ``bench selfsup-grasp``."""

from __future__ import annotations

from pathlib import Path

from binpick.bench.report_html import bars_svg, fmt_num, fmt_pct, write_bench_page

__all__ = ["markdown_tables", "write_bench_report"]

_NAMES = {"image": "Method (1) whole image", "box": "Method (2) detection box", "contour": "Method (3) contour"}


def _pm(mean, sd, fmt: str = "{:.2f}") -> str:
    return "–" if mean is None else f"{fmt.format(mean)} ± {fmt.format(sd)}"


def _table3(res: dict) -> list[str]:
    paper = res["paper"]["table3"]
    out = ["## Table 3: pose errors by sampling method (200 patches): ours / paper", "",
           "| method | position success | position error (mm) | attitude success | attitude error (deg) | "
           "pose success |", "|---|---|---|---|---|---|"]
    for r in res["table3"].values():
        m = r["sampling"]
        p = paper[m]
        out.append(f"| {_NAMES[m]} ({r.get('n', 0)} parts) | {fmt_pct(r.get('position_success'), 1)} / "
                   f"{fmt_pct(p['position_success'], 1)} | {_pm(r.get('position_error_mm'), r.get('position_error_sd_mm'))}"
                   f" / {_pm(*p['position_error_mm'])} | {fmt_pct(r.get('attitude_success'), 1)} / "
                   f"{fmt_pct(p['attitude_success'], 1)} | {_pm(r.get('attitude_error_deg'), r.get('attitude_error_sd_deg'))}"
                   f" / {_pm(*p['attitude_error_deg'])} | {fmt_pct(r.get('pose_success'), 1)} / "
                   f"{fmt_pct(p['pose_success'], 1)} |")
    return out


def _table4(res: dict) -> list[str]:
    paper = res["paper"]["table4"]
    out = ["", "## Table 4: patches vs errors and time (method 3): ours / paper", "",
           "| patches | position error (mm) | attitude error (deg) | inference (s, CPU / paper's GPU) |",
           "|---|---|---|---|"]
    for n, r in res["table4"].items():
        p = paper.get(int(n))
        out.append(f"| {n} | {_pm(r.get('position_error_mm'), r.get('position_error_sd_mm'))} / "
                   f"{fmt_num(p[0] if p else None)} | {_pm(r.get('attitude_error_deg'), r.get('attitude_error_sd_deg'))}"
                   f" / {fmt_num(p[1] if p else None)} | {fmt_num(r.get('seconds'), '{:.3f}')} / "
                   f"{fmt_num(p[2] if p else None)} |")
    return out


def markdown_tables(res: dict) -> str:
    ap, picks, att = res["ap"], res["picks"], res["attempts"]
    out = _table3(res) + _table4(res)
    out += ["", "## Segmentation and picking", "", "| measure | ours | paper |", "|---|---|---|",
            f"| mask AP [.5:.95] / AP50 ({ap.get('n_images')} held-out bins) | {fmt_num(ap.get('segm_ap'), '{:.3f}')} / "
            f"{fmt_num(ap.get('segm_ap50'), '{:.3f}')} | {res['paper']['mask_ap']['segm_ap']} / "
            f"{res['paper']['mask_ap']['segm_ap50']} (COCO) |",
            f"| box AP [.5:.95] / AP50 | {fmt_num(ap.get('bbox_ap'), '{:.3f}')} / "
            f"{fmt_num(ap.get('bbox_ap50'), '{:.3f}')} | – (Table 1's numbers are not in the text) |",
            f"| instance segmentation per {'×'.join(str(v) for v in ap.get('size') or ['?'])} image, score ≥ 0.5, 2 threads | "
            f"{fmt_num(ap.get('instances_ms_2threads'), '{:.0f}')} ms (CPU) | – |",
            f"| self-supervised attempts (held / labelled / skipped) | {att['successes']} / {att['n_samples']} / "
            f"{sum(att['skipped'].values())} | – |",
            f"| grasp success ({picks['attempts']} attempts, cluttered bins) | {fmt_pct(res['grasp_success'], 1)} | – |",
            f"| 200-patch inference | {fmt_num(res.get('inference_s_200'), '{:.3f}')} s (CPU) | "
            f"{res['paper']['inference_s_200']} s ({res['paper']['gpu']}, with segmentation) |",
            f"| parts scored in Tables 3–4 (without a known-good grasp) | {res['table_targets']} "
            f"({res['targets_without_known_grasp']}) | 833 Cornell images |"]
    if picks.get("failure_reasons"):
        out += ["", "Failed grasps: " + ", ".join(f"{k} {v}" for k, v in picks["failure_reasons"].items())]
    return "\n".join(out) + "\n"


def write_bench_report(res: dict, out_dir: Path) -> tuple[Path, Path]:
    """``selfsup_grasp.md`` and ``selfsup_grasp.html`` (tables + plots) under ``out_dir``."""
    md_path, html_path = out_dir / "selfsup_grasp.md", out_dir / "selfsup_grasp.html"
    t3, t4 = res["table3"], res["table4"]
    plots = [bars_svg({_NAMES[r["sampling"]]: r.get("pose_success") for r in t3.values()}, "pose success by method"),
             bars_svg({str(n): r.get("position_error_mm") for n, r in t4.items()}, "position error (mm) vs patches",
                      scale=40.0),
             bars_svg({str(n): r.get("seconds") for n, r in t4.items()}, "inference seconds vs patches", scale=2.0),
             bars_svg({"grasp success": res["grasp_success"]}, "picking")]
    write_bench_page(markdown_tables(res), plots, md_path, html_path, "bench selfsup-grasp")
    return md_path, html_path
