"""``binpick detect``: a recipe's perception on image files, candidates to JSON, overlays to a folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import console, friendly_errors, results


@friendly_errors(recipe="--set")
def detect(
    json_out: Annotated[Path, typer.Option("--json", help="Where to write the candidates (JSON).")],
    rgb: Annotated[Path, typer.Option("--rgb", help="A colour image, or a folder of them.")],
    camera: Annotated[Path, typer.Option("--camera", help="The camera's calibration: the OpenCV YAML that "
                                                         "`binpick calibrate camera` writes.")],
    recipe: Annotated[str, typer.Option("--recipe", help="Recipe whose perception runs: binpick (no training) "
                                                         "or unet-watershed (with --model).")] = "binpick",
    depth: Annotated[Path | None, typer.Option("--depth", help="A depth image or a folder (pairs by stem): "
                                                               ".npy metres, or 16-bit PNG (see --depth-scale).")]
    = None,
    depth_scale: Annotated[float | None, typer.Option("--depth-scale", help="Metres per unit of an integer depth "
                                                                            "image: 0.001 for millimetres.")] = None,
    pose: Annotated[Path | None, typer.Option("--pose", help="T_base_camera (4x4, metres; FileStorage YAML or "
                                                             "text): adds point_base_m.")] = None,
    model: Annotated[Path | None, typer.Option("--model", help="An onboarded model folder, for recipes that "
                                                               "learn (unet-watershed).")] = None,
    empty: Annotated[Path | None, typer.Option("--empty", help="Depth image of the empty bin from the same camera "
                                                               "(binpick: what is not a part).")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="Folder for an overlay PNG per image.")] = None,
    overrides: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a recipe config field, e.g. --set seal.cup_radius_m=0.01.")] = None,
) -> None:
    """Find pick candidates in image files; unreadable files are skipped, named and counted."""
    from binpick.atomic_io import write_json_atomic
    from binpick.cell.camera_files import read_intrinsics, read_pose
    from binpick.errors import ConfigError
    from binpick.perception.frame_files import load_frame, pair_files
    from binpick.recipes.detect_files import T_VIEW, candidate_record, detect_frame, overlay, write_overlay
    from binpick.recipes.registry import RECIPES, get_recipe

    entry = get_recipe(recipe)
    if entry.files is None:
        on_files = ", ".join(n for n, e in RECIPES.items() if e.files is not None)
        raise ConfigError(f"recipe {recipe}'s perception drives the robot (it looks again from the arm) and cannot "
                          f"run on image files; recipes that can: {on_files}")
    cfg = entry.config(overrides)
    if depth_scale is not None and not depth_scale > 0:
        raise ConfigError(f"--depth-scale {depth_scale} must be > 0 metres per unit (0.001 for millimetres)")
    intr = read_intrinsics(camera)
    T_base_camera = read_pose(pose) if pose is not None else T_VIEW
    perceive = entry.files(model, cfg)
    if empty is not None:
        perceive = _with_empty(perceive, empty, depth_scale, intr)
    pairs, skipped = pair_files(rgb, depth)
    skipped = [{"file": f, "reason": r} for f, r in skipped]
    images = []
    with console.status(f"detecting in {len(pairs)} images…") as status:
        for i, pair in enumerate(pairs):
            status.update(f"detecting in {pair.rgb.name} ({i + 1}/{len(pairs)})…")
            frame, why = load_frame(pair, intr, T_base_camera, depth_scale)
            if frame is None:
                skipped.append({"file": str(pair.rgb), "reason": why})
                console.print(f"skipped {why}")
                continue
            try:
                candidates, ms = detect_frame(perceive, frame)
            except ConfigError as e:  # e.g. no depth for a recipe that needs it: this image cannot be run
                skipped.append({"file": str(pair.rgb), "reason": str(e)})
                console.print(f"skipped {pair.rgb.name}: {e}")
                continue
            records = [candidate_record(c, frame, pose is not None) for c in candidates]
            entry_out = {"file": str(pair.rgb), "depth_file": None if pair.depth is None else str(pair.depth),
                         "ms": round(ms, 1), "candidates": records}
            if out is not None:
                entry_out["overlay"] = str(write_overlay(Path(out) / f"{pair.rgb.stem}.overlay.png",
                                                         overlay(frame, candidates, records)))
            images.append(entry_out)
    if not images and skipped:  # nothing to report: the input itself is bad
        from binpick.errors import ImageError

        first = skipped[0]
        why = first["reason"] if Path(first["file"]).name in first["reason"] else \
            f"{Path(first['file']).name}: {first['reason']}"
        raise ImageError(f"no image could be read ({len(skipped)} skipped); {why}")
    n_cand = sum(len(im["candidates"]) for im in images)
    write_json_atomic(json_out, {"recipe": recipe, "camera": str(camera), "pose": None if pose is None else str(pose),
                                 "images": images, "skipped": skipped,
                                 "counts": {"images": len(images), "skipped": len(skipped), "candidates": n_cand}})
    results.print(f"{len(images)} images, {n_cand} candidates, {len(skipped)} skipped → {json_out}")


def _with_empty(perceive, path: Path, depth_scale: float | None, intr):
    """``perceive`` given the empty bin's depth image (a recipe that uses one: binpick)."""
    import dataclasses

    from binpick.errors import ConfigError
    from binpick.perception.frame_files import read_depth

    if not hasattr(perceive, "empty_m"):
        raise ConfigError("--empty is for recipe binpick (the others learn what a part looks like)")
    d, why = read_depth(path, depth_scale)
    if d is None:
        raise ConfigError(f"--empty {path}: {why}")
    if d.shape != (intr.height, intr.width):
        raise ConfigError(f"--empty {path} is {d.shape[1]}x{d.shape[0]} but the camera {intr.width}x{intr.height}")
    return dataclasses.replace(perceive, empty_m={"overhead": d})
