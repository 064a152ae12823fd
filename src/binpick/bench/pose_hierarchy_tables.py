"""Markdown (ours beside the thesis's) and a small HTML page for ``bench pose-hierarchy``."""

from __future__ import annotations

from pathlib import Path

from binpick.bench.report_html import bars_svg, write_bench_page
from binpick.bench.stop_detection import stop_markdown

__all__ = ["markdown_tables", "write_bench_report"]

_KINDS = ("normal", "position", "occlusion")


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def _num(x, fmt: str = "{:.1f}") -> str:
    return "–" if x is None else fmt.format(x)


def _attempts(res: dict, scenario: str) -> str:
    rates = res["scenarios"].get(scenario, {}).get("rates", {})
    return f"{rates.get('in_scope_attempts', 0)} of {rates.get('attempts', 0)} attempts"


def markdown_tables(res: dict) -> str:
    """The bench result as markdown: the thesis's experiments, the models, then each scenario's failures."""
    paper, err = res["paper"], res["pose_errors"]
    scen = res["scenarios"]
    det = res["detector"]
    out = [
        "## Seed 001 in the cell: ours / thesis", "",
        "| measure | ours | thesis |", "|---|---|---|",
        f"| success, horizontal parts ({_attempts(res, 'horizontal')}) | {_pct(res['success_horizontal'])} | "
        f"{_pct(paper['success_horizontal'])} ({paper['trials_horizontal']} trials) |",
        f"| success, random parts ≤ 29° ({_attempts(res, 'random')}) | {_pct(res['success_random'])} | "
        f"{_pct(paper['success_random'])} ({paper['trials_random']} trials) |",
        f"| selection phase success (random bins) | {_pct(res['selection_success'])} | "
        f"{_pct(paper['selection_success'])} |",
        f"| eq (7.1) whole system, {paper['horizontal_share']:.0%} horizontal | {_pct(res['expected_performance'])} | "
        f"{_pct(paper['expected_performance'])} |",
        f"| failed attempts at a part another lay on (missed occlusions) | {_pct(res['occlusion_miss_rate'])} | "
        f"≈ {_pct(paper['occlusion_miss_rate'])} of failures ({paper['occlusion_trials']} trials) |",
        f"| aligning iterations per attempt (mean) | {_num(res.get('aligning_iterations_mean'))} | "
        f"typically {paper['aligning_iterations']} |",
        f"| normal error, held-out (mean / within ±{paper['grip_tolerance']['deg']:g}°) | "
        f"{_num(err['normal']['mean_deg'])}° / {_pct(err['normal'].get('within_7deg'))} | grip tolerance ±7° |",
        f"| position error, held-out (mean / within ±{paper['grip_tolerance']['mm']:g} mm) | "
        f"{_num(err['position']['mean_mm'])} mm / {_pct(err['position'].get('within_6mm'))} | grip tolerance ±6 mm |",
        f"| held-out pose samples | {err['n']} | – ({paper['pose_samples']} training images) |",
        f"| detector precision / recall (held-out scenes: {det.get('test_scenes', '–')}) | "
        f"{_num(det.get('precision'), '{:.3f}')} / {_num(det.get('recall'), '{:.3f}')} | – |",
        f"| occlusion CNN validation accuracy | {_pct(res.get('occlusion_val_accuracy'))} | – |",
        f"| HOG detection, ms per {res.get('frame', '640×480')} frame / per 778×583 image | "
        f"{_num(res.get('hog_ms'), '{:.0f}')} / {_num(res.get('hog_ms_778x583'), '{:.0f}')} | – / "
        f"{paper['hog_ms']:.0f} ({paper['machine']}) |",
        f"| HOG training time | {_num(res['train_seconds'].get('hog'), '{:.0f}')} s | – |",
        "", "## The CNNs: batch-1 inference, memory, training", "",
        "| model | ms (ours / thesis) | memory MB (ours / thesis) | training (ours / thesis) | parameters |",
        "|---|---|---|---|---|",
    ]
    for k in _KINDS:
        t = res["training"].get(k, {})
        out.append(f"| {k} | {_num(res['ms'].get(k), '{:.2f}')} / {paper['ms'][k]:.0f} | "
                   f"{_num(res['memory_mb'].get(k), '{:.0f}')} / {paper['memory_mb'][k]} | "
                   f"{_num(res['train_seconds'].get(k, 0) / 60, '{:.1f}')} min (2-core CPU) / "
                   f"≈ {paper['train_hours_per_model']:.0f} h | {t.get('params') or '–'} |")
    for name, s in scen.items():
        r = s.get("rates", {})
        out += ["", f"## {name} bins: {s.get('episodes', '–')} bins, {r.get('attempts', 0)} attempts", "",
                f"success {_pct(r.get('success_rate'))} within the tilt limit, {_pct(r.get('success_rate_all'))} over "
                f"all attempts; selection {_pct(r.get('selection_success'))}; "
                f"time per pick {_num(s.get('wall_s_per_pick'))} s wall / {_num(s.get('sim_s_per_pick'))} s simulated"]
        if r.get("failure_reasons"):
            out.append("Failed attempts: " + ", ".join(f"{k} {v}" for k, v in r["failure_reasons"].items()))
        if s.get("leftover_reasons"):
            out.append("Left in the bins: " + ", ".join(f"{k} {v}" for k, v in s["leftover_reasons"].items()))
    out += stop_markdown(res.get("stop_reasons"))
    return "\n".join(out) + "\n"


def write_bench_report(res: dict, out_dir: Path) -> tuple[Path, Path]:
    """``pose_hierarchy.md`` and ``pose_hierarchy.html`` (tables + plots) under ``out_dir``."""
    md_path, html_path = out_dir / "pose_hierarchy.md", out_dir / "pose_hierarchy.html"
    paper = res["paper"]
    short = {"success_horizontal": "horiz", "success_random": "random", "selection_success": "select",
             "expected_performance": "eq 7.1", "occlusion_miss_rate": "occl"}
    rates: dict[str, float | None] = {}
    for k, label in short.items():
        rates[label] = res.get(k)
        rates[label + "*"] = paper[k]
    plots = [bars_svg(rates, "success rates and the share of failures from missed occlusions (* the thesis)"),
             bars_svg(dict(res["ms"]), "batch-1 ms per CNN (thesis: 43–55 ms on its laptop)",
                      scale=max(5.0, *[v or 0.0 for v in res["ms"].values()]))]
    write_bench_page(markdown_tables(res), plots, md_path, html_path, "bench pose-hierarchy")
    return md_path, html_path
