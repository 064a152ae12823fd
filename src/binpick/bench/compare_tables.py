"""The comparison bench's markdown table and HTML page (bar plots of success, clearance and picks/h)."""

from __future__ import annotations

from pathlib import Path

from binpick.bench.report_html import bars_svg, fmt_num, fmt_pct, write_bench_page

__all__ = ["markdown_tables", "write_bench_report"]

_COLUMNS = ("recipe", "group", "bins", "success (picked / attempts)", "clearance", "picks / cell h",
            "onboarding s", "manual labels", "perception ms (median)", "cycles / pick", "failure reasons")


def _row(name: str, group: str, v: dict) -> str:
    reasons = ", ".join(f"{k} {n}" for k, n in sorted(v.get("failure_reasons", {}).items())) or "–"
    cells = (name, group, str(v.get("bins", "–")),
             f"{fmt_pct(v.get('success_rate'), 1)} ({v.get('picked', 0)} / {v.get('attempts', 0)})",
             fmt_pct(v.get("clearance"), 1), fmt_num(v.get("picks_per_hour"), "{:.0f}"),
             fmt_num(v.get("onboarding_s"), "{:.0f}"), str(v.get("manual_labels", "–")),
             fmt_num(v.get("perception_ms"), "{:.1f}"), fmt_num(v.get("cycles_per_pick"), "{:.2f}"), reasons)
    return "| " + " | ".join(cells) + " |"


def markdown_tables(result: dict) -> str:
    """One row per recipe and group (then ``all``), and what was skipped and why."""
    lines = ["## Every recipe on the same bins", "",
             "| " + " | ".join(_COLUMNS) + " |", "|" + "---|" * len(_COLUMNS)]
    for name, groups in result["recipes"].items():
        lines += [_row(name, g, v) for g, v in groups.items() if g != "all" and v]
        if groups.get("all"):
            lines.append(_row(name, "**all**", groups["all"]))
    lines += ["", "Groups: " + "; ".join(f"{g}: {d}" for g, d in result["groups"].items()) + ".",
              "Mesh parts of group c: " + ", ".join(Path(p).name for p in result["mesh_parts"]) + "."]
    if result.get("skipped"):
        lines += ["", "Not run:"]
        lines += [f"- {name} on {what}: {why}" for name, items in result["skipped"].items()
                  for what, why in items.items()]
    return "\n".join(lines) + "\n"


def write_bench_report(result: dict, out_dir: Path, stem: str = "bench_compare") -> tuple[Path, Path]:
    """``<stem>.md`` and ``<stem>.html`` (the table, and bars per group) in ``out_dir``."""
    md, page = out_dir / f"{stem}.md", out_dir / f"{stem}.html"
    plots = []
    groups = sorted({g for v in result["recipes"].values() for g in v if g != "all"})
    for g in groups:
        for key, title, scale in (("success_rate", "success", 1.0), ("clearance", "clearance", 1.0),
                                  ("picks_per_hour", "picks per cell hour", 1200.0)):
            vals = {n: v[g].get(key) for n, v in result["recipes"].items() if v.get(g)}
            if vals:
                plots.append(bars_svg(vals, f"group {g}: {title}", scale))
    write_bench_page(markdown_tables(result), plots, md, page, "binpick bench compare")
    return md, page
