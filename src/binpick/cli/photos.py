"""``binpick photos``: the photos a user would shoot, taken in the simulated cell."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import PartOpt, SeedOpt, SetOpt, console, ensure_offscreen_gl, friendly_errors, results


@friendly_errors(cell="--set")
def photos(
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    light: Annotated[
        list[str] | None, typer.Option("--light", help="Light preset for backgrounds and parts; repeat for several "
                                                 "(default: strong and weak).")
    ] = None,
    part: PartOpt = None,
    board_views: Annotated[int, typer.Option("--board-views", help="Calibration views per camera group.")] = 24,
    backgrounds: Annotated[
        int, typer.Option("--backgrounds", help="Backgrounds per camera: the --light ones, the other presets, "
                                                "then varied_NN random lights (seed 000 datasets C, D use 8).")
    ] = 8,
    interferent_parts: Annotated[
        int, typer.Option("--interferent-parts", help="Other built-in parts photographed as interferents.")
    ] = 2,
    clutter: Annotated[int, typer.Option("--clutter", help="Procedural clutter objects photographed (0–3).")] = 3,
    part_poses: Annotated[int, typer.Option("--part-poses", help="Photos per part: flat, then dropped on other "
                                                                 "faces.")] = 3,
    seed: SeedOpt = 0,
    overrides: SetOpt = None,
) -> None:
    """Backgrounds of the empty bin under varied light, one photo of each part and of each interferent,
    checkerboard views, all from the cell's cameras."""
    ensure_offscreen_gl()
    from binpick.cell.sim.config import SimCellConfig
    from binpick.cell.sim.photo_config import PhotoSessionConfig
    from binpick.cell.sim.photo_session import shoot_photos
    from binpick.config_override import apply_overrides

    lights = {"lights": tuple(light)} if light else {}  # default: strong and weak
    session = PhotoSessionConfig(**lights, parts=tuple(part or ("bracket",)), board_views=board_views,
                                 backgrounds=backgrounds, interferent_parts=interferent_parts, clutter=clutter,
                                 part_poses=part_poses, seed=seed)
    cell_cfg = apply_overrides(SimCellConfig(), list(overrides or []))
    t0 = time.perf_counter()
    with console.status("shooting…") as status:
        manifest = shoot_photos(out, session, cell_cfg, progress=lambda m: status.update(f"shooting {m}…"))
    counts = ", ".join(f"{len(v)} {k}" for k, v in manifest["files"].items())
    results.print(f"photos: {counts} → {out} ({time.perf_counter() - t0:.0f} s)")
