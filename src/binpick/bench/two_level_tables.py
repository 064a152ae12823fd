"""Markdown tables (ours beside the paper's) and a small HTML report for ``bench two-level``."""

from __future__ import annotations

from pathlib import Path

from binpick.bench.report_html import bars_svg, fmt_num, fmt_pct, write_bench_page
from binpick.bench.stop_detection import stop_markdown

__all__ = ["markdown_tables", "write_bench_report"]


def _pct(x) -> str:
    return fmt_pct(x, 0)


def _num(x, fmt: str = "{:.2f}") -> str:
    return fmt_num(x, fmt)


def markdown_tables(res: dict) -> str:
    paper = res["paper"]
    conds = list(next(iter(res["table1"].values())))
    out = ["## Table 1: first-level success (ours / paper)", "",
           "| condition | " + " | ".join(f"{v}" for v in res["table1"]) + " |",
           "|---|" + "---|" * len(res["table1"])]
    for c in conds:
        out.append(f"| {c} | " + " | ".join(
            f"{_pct(res['table1'][v][c])} / {_pct(paper['table1'].get(v, {}).get(c))}" for v in res["table1"]) + " |")
    cfn_t1 = res.get("table1_cfn_alone") or {}
    if cfn_t1:
        out += ["", "Paper-faithful row, the CFN alone (the paper's first level, no fine step; ours / paper):", "",
                "| condition | " + " | ".join(cfn_t1) + " |", "|---|" + "---|" * len(cfn_t1)]
        for c in conds:
            out.append(f"| {c} | " + " | ".join(
                f"{_pct(cfn_t1[v].get(c))} / {_pct(paper['table1'].get(v, {}).get(c))}" for v in cfn_t1) + " |")
    out += ["", "## Fig 9: first-level position error, mean absolute (mm)", "",
            "First level = the CFN refined by the segmenter on an overhead crop; CFN alone = the paper's first level.",
            "", "| dataset | x | y | CFN alone x | CFN alone y | trials | paper |", "|---|---|---|---|---|---|---|"]
    cfn = res.get("cfn_position_error_mm", {})
    for v, e in res["position_error_mm"].items():
        p, c = paper["position_error_mm"].get(v), cfn.get(v, {})
        out.append(f"| {v} | {e['x']:.1f} | {e['y']:.1f} | {_num(c.get('x'), '{:.1f}')} | {_num(c.get('y'), '{:.1f}')} "
                   f"| {e['n']} | " + (f"x {p['x']}, y {p['y']}" if p else "–") + " |")
    out += ["", "Per light condition (first level x / y, mm):", "",
            "| dataset | " + " | ".join(conds) + " |", "|---|" + "---|" * len(conds)]
    for v, e in res["position_error_mm"].items():
        by = e.get("by_condition", {})
        out.append(f"| {v} | " + " | ".join(
            f"{by[c]['x']:.1f} / {by[c]['y']:.1f}" if c in by else "–" for c in conds) + " |")
    out += ["", "## Fig 11: second-level F1 (eq 27)", "",
            "Silhouette = the part contour the second level takes; network = every pixel the network marks.", "",
            "| condition | F1 silhouette | F1 network | images |", "|---|---|---|---|"]
    net = res.get("f1_network", {})
    for c, f in res["f1"].items():
        if not c.startswith("_"):
            out.append(f"| {c} | {_num(f, '{:.3f}')} | {_num(net.get(c), '{:.3f}')} | {res['f1']['_images'][c]} |")
    out.append(f"\nPaper: average F1 0.92; −8 %/−14 % at yaw ±10°/±20°, −7 %/−13 % pitch, −2 %/−4 % roll 30°/60°.")
    p, pp = res["picks"], paper["picks"]
    out += ["", "## §4.3: picking in random light with interferents", "", "| measure | ours | paper |", "|---|---|---|",
            f"| attempts | {p['attempts']} | 400 |", f"| success rate | {_pct(p['success_rate'])} | ~100 % |",
            f"| iterations mean / max | {_num(p['iterations_mean'])} / {_num(p['iterations_max'], '{:.0f}')} | "
            f"{pp['iterations_mean']} / {pp['iterations_max']} |",
            f"| first-level time (s, wall) | {_num(p['first_level_s'])} | {pp['first_level_s']} |",
            "| first level to the nearest part centre (mm): fix / CFN alone | "
            f"{_num(p.get('first_level_error_mm'), '{:.1f}')} / {_num(p.get('cfn_error_mm'), '{:.1f}')} | |",
            f"| time per pick (s, wall) | {_num(p['s_per_pick'])} | {pp['s_per_pick']} |",
            f"| time per pick (s, simulated) | {_num(p['sim_s_per_pick'])} | |"]
    out += stop_markdown(res.get("stop_reasons"))
    return "\n".join(out) + "\n"


def write_bench_report(res: dict, out_dir: Path) -> tuple[Path, Path]:
    """``two_level.md`` and ``report.html`` (tables + bar plots) under ``out_dir``."""
    md_path, html_path = out_dir / "two_level.md", out_dir / "report.html"
    plots = [bars_svg(res["table1"][v], f"Table 1, dataset {v}") for v in res["table1"]]
    plots.append(bars_svg({c: f for c, f in res["f1"].items() if not c.startswith("_")}, "Fig 11: F1"))
    write_bench_page(markdown_tables(res), plots, md_path, html_path, "bench two-level")
    return md_path, html_path
