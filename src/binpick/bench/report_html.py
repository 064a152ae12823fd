"""The small HTML page every bench writes beside its JSON: its markdown tables and SVG bar plots."""

from __future__ import annotations

import html
from pathlib import Path

from binpick.atomic_io import write_bytes_atomic

__all__ = ["bars_svg", "fmt_num", "fmt_pct", "write_bench_page"]


def fmt_pct(x: float | None, digits: int = 0) -> str:
    """A share as a percentage for a markdown cell; ``–`` when not measured."""
    return "–" if x is None else f"{100 * x:.{digits}f} %"


def fmt_num(x: float | None, fmt: str = "{:.2f}") -> str:
    """A number for a markdown cell; ``–`` when not measured."""
    return "–" if x is None else fmt.format(x)


def bars_svg(values: dict[str, float | None], title: str, scale: float = 1.0) -> str:
    """Horizontal bars of ``values`` (drawn against ``scale`` as the full width), with their numbers."""
    w, bar = 60, 18
    rows = []
    for i, (k, v) in enumerate(values.items()):
        v = v or 0.0
        rows.append(f'<text x="0" y="{i * 24 + 14}" font-size="11">{html.escape(str(k))}</text>'
                    f'<rect x="{w}" y="{i * 24}" width="{300 * min(v / scale, 1.0):.0f}" height="{bar}" '
                    f'fill="#1f77b4"/><text x="{w + 305}" y="{i * 24 + 14}" font-size="11">{v:.3g}</text>')
    return (f'<h3>{html.escape(title)}</h3><svg width="420" height="{24 * len(values)}" '
            f'xmlns="http://www.w3.org/2000/svg">{"".join(rows)}</svg>')


def write_bench_page(markdown: str, plots: list[str], md_path: Path, html_path: Path, title: str) -> None:
    """``markdown`` to ``md_path``; a page with it and ``plots`` (SVG/HTML snippets) to ``html_path``."""
    write_bytes_atomic(md_path, markdown.encode())
    doc = (f'<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title></head>'
           f'<body style="font-family:sans-serif;max-width:1000px;margin:auto"><pre>{html.escape(markdown)}</pre>'
           f'{"".join(plots)}</body></html>')
    write_bytes_atomic(html_path, doc.encode())
