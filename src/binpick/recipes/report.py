"""``runs/<time>/report.html``: what the demo did, from photos to the per-pick table.

Plain HTML with inline SVG training curves; images are copied next to it under
``assets/``, so the folder can be zipped and opened anywhere.
"""

from __future__ import annotations

import html
import json
import shutil
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from binpick.atomic_io import write_bytes_atomic, write_png_atomic

__all__ = ["write_report", "write_pick_report", "svg_curves"]


def svg_curves(series: dict[str, Sequence[float]], title: str, width: int = 420, height: int = 180) -> str:
    """An inline SVG line plot of named series over epochs (each scaled to its own range)."""
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]
    pad = 30
    lines, legend = [], []
    for k, (name, ys) in enumerate(series.items()):
        ys = [float(y) for y in ys if y is not None]
        if len(ys) < 1:
            continue
        lo, hi = min(ys), max(ys)
        span = hi - lo or 1.0
        pts = [(pad + i * (width - 2 * pad) / max(len(ys) - 1, 1), height - pad - (y - lo) / span * (height - 2 * pad))
               for i, y in enumerate(ys)]
        c = colours[k % len(colours)]
        lines.append(f'<polyline fill="none" stroke="{c}" stroke-width="2" points="'
                     + " ".join(f"{x:.1f},{y:.1f}" for x, y in pts) + '"/>')
        legend.append(f'<text x="{pad + 150 * k}" y="14" fill="{c}" font-size="11">{html.escape(name)} '
                      f'({ys[0]:.3g} → {ys[-1]:.3g})</text>')
    return (f'<svg width="{width}" height="{height}" xmlns="http://www.w3.org/2000/svg">'
            f'<rect width="100%" height="100%" fill="#fafafa"/>{"".join(legend)}{"".join(lines)}'
            f'<text x="{pad}" y="{height - 8}" font-size="11">{html.escape(title)} (epochs →)</text></svg>')


def _history_svg(model_dir: Path, title: str) -> str:
    path = model_dir / "history.json"
    if not path.is_file():
        return f"<p>no training history in {html.escape(str(model_dir))}</p>"
    hist = json.loads(path.read_text())
    epochs = hist if isinstance(hist, list) else hist.get("epochs", [])
    metrics = [k for k in (epochs[0] if epochs else {}) if k.startswith("val_") and k != "val_loss"][:1]
    keys = [k for k in ("train_loss", "val_loss", *metrics) if epochs and k in epochs[0]]
    return svg_curves({k: [e[k] for e in epochs] for k in keys}, title)


def _copy(src: Path, assets: Path, name: str) -> str | None:
    if not src.is_file():
        return None
    assets.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, assets / name)
    return f"assets/{name}"


def _img(rel: str | None, caption: str, width: int = 260) -> str:
    if rel is None:
        return ""
    return (f'<figure style="display:inline-block;margin:4px"><img src="{rel}" width="{width}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _synth_samples(data: Path, level: int, assets: Path, n: int = 3) -> list[str]:
    """``n`` images spread over a dataset (and, for level 2, their masks), copied into ``assets``."""
    images = sorted((data / "images").glob("*.png"))
    out = []
    for i, img in enumerate(images[:: max(1, len(images) // n)][:n]):
        out.append(_img(_copy(img, assets, f"synth{level}_{i}.png"), f"level {level} sample {img.stem}", 200))
        mask = data / "masks" / img.name
        if level == 2 and mask.is_file():
            m = cv2.imread(str(mask), cv2.IMREAD_GRAYSCALE)
            write_png_atomic(assets / f"mask{level}_{i}.png", np.repeat((m > 0).astype(np.uint8)[..., None] * 255, 3, 2))
            out.append(_img(f"assets/mask{level}_{i}.png", "its mask", 200))
    return out


def _pick_table(records: list[dict]) -> str:
    cols = [c for c in ("attempt", "part_name", "reason", "iterations", "looks", "first_level_error_mm", "tilt_deg",
                        "score", "sim_s", "wall_s") if any(r.get(c) is not None for r in records)]
    head = "".join(f"<th>{c}</th>" for c in cols)
    rows = []
    for r in records:
        cells = []
        for c in cols:
            v = r.get(c)
            cells.append(f"<td>{v:.1f}</td>" if isinstance(v, float) else f"<td>{html.escape(str(v))}</td>")
        rows.append(f'<tr style="background:{"#eaffea" if r.get("success") else "#ffecec"}">{"".join(cells)}</tr>')
    return f'<table border="1" cellspacing="0" cellpadding="3"><tr>{head}</tr>{"".join(rows)}</table>'


def write_report(run_dir: Path, models, result: dict, overlays: dict[str, np.ndarray], timings: dict[str, float],
                 title: str = "binpick demo") -> Path:
    """Write ``run_dir/report.html`` (and ``assets/``); returns its path."""
    run_dir = Path(run_dir)
    assets = run_dir / "assets"
    photos = models.photos
    part_dirs = sorted(p for p in (photos / "parts").glob("*") if p.is_dir())
    photo_imgs = [_img(_copy(photos / "backgrounds" / "overhead" / "strong.png", assets, "bg_overhead.png"),
                       "overhead background"),
                  _img(_copy(photos / "backgrounds" / "wrist_left" / "strong.png", assets, "bg_wrist.png"),
                       "wrist_left background")]
    photo_imgs += [_img(_copy(d / "overhead_strong.png", assets, f"part_{d.name}.png"), f"part photo: {d.name}")
                   for d in part_dirs]
    synth_imgs = [html_img for level, data in ((1, models.locator_data), (2, models.segmenter_data))
                  for html_img in _synth_samples(data, level, assets)]
    for name, rgb in overlays.items():
        write_png_atomic(assets / f"overlay_{name}.png", rgb)
    overlay_imgs = [_img(f"assets/overlay_{n}.png", n.replace("_", " "), 320) for n in overlays]
    s = result["summary"]
    summary = (f"picked {s['picked']} of {s['attempts']} attempts, {s['remaining']} left in the bin; "
               f"servo iterations mean {s.get('iterations_mean')}, max {s.get('iterations_max')}; first-level error "
               f"mean {s.get('first_level_error_mm_mean')} mm; {s['wall_s_per_pick']:.2f} s wall per pick")
    steps = "".join(f"<li>{html.escape(k)}: {v:.0f} s</li>" for k, v in timings.items())
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title></head>
<body style="font-family:sans-serif;max-width:1100px;margin:auto">
<h1>{html.escape(title)}</h1><p>{html.escape(summary)}</p><ul>{steps}</ul>
<h2>1. Photos (what a user shoots)</h2>{''.join(photo_imgs)}
<h2>2. Synthetic training data</h2>{''.join(synth_imgs)}
<h2>3. Training</h2>{_history_svg(models.locator, 'locator (CFN)')} {_history_svg(models.segmenter, 'segmenter (U-Net)')}
<h2>4. Detection and segmentation</h2>{''.join(overlay_imgs)}
<h2>5. Picks</h2>{_pick_table(result.get('records', []))}
</body></html>"""
    out = run_dir / "report.html"
    write_bytes_atomic(out, doc.encode())
    return out


def write_pick_report(run_dir: Path, result: dict, overlays: dict[str, np.ndarray], timings: dict[str, float],
                      title: str, summary: str) -> Path:
    """``run_dir/report.html`` of a run with no trained model to picture: its summary, step times, overlays and
    picks."""
    run_dir = Path(run_dir)
    assets = run_dir / "assets"
    for name, rgb in overlays.items():
        write_png_atomic(assets / f"overlay_{name}.png", rgb)
    overlay_imgs = [_img(f"assets/overlay_{n}.png", n.replace("_", " "), 480) for n in overlays]
    steps = "".join(f"<li>{html.escape(k)}: {v:.0f} s</li>" for k, v in timings.items())
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title></head>
<body style="font-family:sans-serif;max-width:1100px;margin:auto">
<h1>{html.escape(title)}</h1><p>{html.escape(summary)}</p><ul>{steps}</ul>
<h2>1. What the overhead camera's depth gives (candidates in the order they are tried)</h2>{''.join(overlay_imgs)}
<h2>2. Picks</h2>{_pick_table(result.get('records', []))}
</body></html>"""
    out = run_dir / "report.html"
    write_bytes_atomic(out, doc.encode())
    return out
