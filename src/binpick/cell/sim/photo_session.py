"""``binpick photos``: shoot in the cell what a user would shoot with real cameras.

Seed 000 §3.1/§4.3.1: a few photos of the empty workspace and one of each part
are all the synthesis needs. Layout written under ``DIR``::

    manifest.json                      what was shot, the cameras' image sizes, the board, the plane distances
    backgrounds/<camera>/<light>.png   the empty bin (overhead; wrist pair 30 cm above the grasp height)
                                       under each requested light, then the other presets (strong, weak,
                                       mixed), then varied_01.png… (seeded random "mixed" lights) up to
                                       ``backgrounds`` per camera (default 8: seed 000's datasets C and D)
    parts/<part>/<camera>_<light>.png  one part alone in the bin, from exactly the background's pose,
                                       under each requested light
    parts/<part>/poseK/<camera>_<light>.png
                                       the same part dropped in another orientation (``part_poses``)
    interferents/<name>/<camera>_<light>.png
                                       one non-target object alone in the bin, under the first light:
                                       the other built-in parts (``interferent_parts``) and procedural
                                       clutter (``clutter_NN``: screws, nuts, clips as the cell's
                                       contamination draws them, one at a time)
    calibration/overhead/view_NN.png   the board moved in front of the fixed overhead camera
    calibration/wrist/view_NN_<camera>.png + tool_poses.json
                                       the board fixed on the floor, the tool moved (stereo and hand-eye)
    sim_truth.json                     what calibration should recover (a real user has no such file)
    manifest.json                      plane distances, the bin floor's height and ``part_height_m``
                                       (each part's height above the floor lying flat, as a ruler gives it)

A real user supplies the same folders from their own cameras.

The shots are taken by :mod:`~binpick.cell.sim.photo_shots` (one scene from every
background camera), :mod:`~binpick.cell.sim.photo_backgrounds`,
:mod:`~binpick.cell.sim.photo_interferents` and :mod:`~binpick.cell.sim.board_photos`;
the settings are :mod:`~binpick.cell.sim.photo_config`'s.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.cell.sim.board_photos import calibration_truth, cell_board, shoot_overhead_board, shoot_wrist_board
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.cell.sim.photo_backgrounds import shoot_more_backgrounds
from binpick.cell.sim.photo_config import PhotoSessionConfig, background_light_names
from binpick.cell.sim.photo_interferents import shoot_interferents
from binpick.cell.sim.photo_shots import WRIST_CAMERAS, shoot_scene

__all__ = ["shoot_photos"]


def shoot_photos(out_dir: Path, cfg: PhotoSessionConfig, cell_cfg: SimCellConfig | None = None,
                 progress: Callable[[str], None] = lambda _msg: None) -> dict:
    """Shoot every photo of the session into ``out_dir``; returns the manifest."""
    out_dir = Path(out_dir)
    base = cell_cfg or SimCellConfig()
    files: dict[str, list[str]] = {"backgrounds": [], "parts": [], "calibration": []}
    heights: dict[str, float] = {}
    for light in cfg.lights:
        progress(f"backgrounds under {light} light")
        cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light=light, seed=cfg.seed,
                                           contamination=False))
        files["backgrounds"] += shoot_scene(cell, out_dir / "backgrounds", "{camera}/" + f"{light}.png", cfg)
        for part in cfg.parts:
            progress(f"part {part} under {light} light")
            cell = SimCell(dataclasses.replace(base, n_parts=1, parts=(part,), light=light, seed=cfg.seed,
                                               contamination=False))
            name = cell.part_types[cell.part_kind[1]].name
            for k, quat in enumerate(_resting_orientations(cfg.part_poses, cfg.seed)):
                cell.place_part(1, cell.config.bin.center_xy_m, quat_wxyz=quat)
                if k == 0:  # lying flat: what a user measures with a ruler
                    heights[name] = float(cell.part_surface_points(1)[:, 2].max() - cell.config.bin.floor_thickness_m)
                folder = out_dir / "parts" / name / (f"pose{k}" if k else "")
                files["parts"] += shoot_scene(cell, folder, "{camera}_" + f"{light}.png", cfg)
    more = background_light_names(cfg)[len(cfg.lights):]
    progress(f"{len(more)} more backgrounds under varied light")
    files["backgrounds_extra"], background_lights = shoot_more_backgrounds(out_dir, cfg, base, more)
    progress("interferents")
    files["interferents"], interferents = shoot_interferents(out_dir, cfg, base, progress)
    progress("calibration board views")
    cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light="strong", seed=cfg.seed))
    files["calibration"] = shoot_overhead_board(cell, out_dir, cfg) + shoot_wrist_board(cell, out_dir, cfg)
    write_json_atomic(out_dir / "sim_truth.json", calibration_truth(cell))
    manifest = _manifest(cell, cfg, {k: [str(Path(p).relative_to(out_dir)) for p in v] for k, v in files.items()})
    manifest["background_lights"] = background_lights  # light settings of the extra backgrounds
    manifest["interferents"] = interferents
    manifest["part_height_m"] = heights  # each part's height above the floor, lying flat (pose 0)
    write_json_atomic(out_dir / "manifest.json", manifest)
    return manifest


def _resting_orientations(n: int, seed: int) -> list[np.ndarray | None]:
    """``n`` part orientations: None (flat, z up) first, then seeded random unit quaternions (wxyz)."""
    rng = np.random.default_rng([seed, 77])
    out: list[np.ndarray | None] = [None]
    for _ in range(max(n, 1) - 1):
        q = rng.normal(size=4)
        out.append(q / np.linalg.norm(q))
    return out


def _manifest(cell: SimCell, cfg: PhotoSessionConfig, files: dict[str, list[str]]) -> dict:
    b = cell.config.bin
    board = cell_board()
    return {
        "source": "binpick sim",
        "session": dataclasses.asdict(cfg),
        "cell": cell.config.to_dict(),
        "board": {"cols": board.cols, "rows": board.rows, "square_m": board.square_m},
        "plane_distance_m": {  # camera to the bin floor along the optical axis, for metric sizes
            "overhead": 1.0,
            **{c: cfg.wrist_height_m + cell.tool.lip_offset_m - cell.tool.camera_offset_m for c in WRIST_CAMERAS},
        },
        "bin_floor_z_m": b.floor_thickness_m,
        "image_size": {n: [s.intrinsics.width, s.intrinsics.height] for n, s in cell.setups.items()},
        "files": files,
    }
