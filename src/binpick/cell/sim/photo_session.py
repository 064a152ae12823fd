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
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_json_atomic, write_png_atomic
from binpick.cell.sim.board import BoardSpec
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import LIGHT_PRESETS, SimCellConfig
from binpick.errors import CellError, ConfigError, UnknownNameError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T, rotation_about_axis

WRIST_CAMERAS = ("wrist_left", "wrist_right", "wrist_center")
BOARD_THICKNESS_M = 0.0052  # the backing plate's back face rests on the floor
BACKGROUND_CAMERAS = ("overhead", "wrist_left", "wrist_right")


@dataclass(frozen=True)
class PhotoSessionConfig:
    lights: tuple[str, ...] = ("strong", "weak")  # backgrounds and part photos (datasets A and B)
    parts: tuple[str, ...] = ("bracket",)
    board_views: int = 24
    wrist_height_m: float = 0.30  # tool above the grasp height for wrist photos (seed 000 §4.3.1)
    seed: int = 0
    backgrounds: int = 8  # backgrounds per camera, requested lights included (seed 000 datasets C, D)
    interferent_parts: int = 2  # other built-in parts photographed as interferents
    clutter: int = 3  # procedural clutter objects photographed as interferents (at most 3)
    part_poses: int = 3  # photos per part: lying flat, then dropped in seeded random orientations
    wrist_positions: int = 5  # wrist backgrounds per light: over the bin centre, then towards its corners

    def __post_init__(self) -> None:
        if not self.lights:
            raise ConfigError("at least one light preset is needed for the photos (e.g. strong)")
        for light in self.lights:
            if light not in LIGHT_PRESETS:
                raise UnknownNameError("light preset", light, LIGHT_PRESETS)
        for name in ("backgrounds", "interferent_parts", "clutter"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"photo session {name} must be a count >= 0, got {v!r}")
        if self.clutter > MAX_CLUTTER:
            raise ConfigError(f"photo session clutter must be at most {MAX_CLUTTER}, got {self.clutter}")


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
        files["backgrounds"] += _shoot_scene(cell, out_dir / "backgrounds", "{camera}/" + f"{light}.png", cfg)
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
                files["parts"] += _shoot_scene(cell, folder, "{camera}_" + f"{light}.png", cfg)
    more = background_light_names(cfg)[len(cfg.lights):]
    progress(f"{len(more)} more backgrounds under varied light")
    files["backgrounds_extra"], background_lights = _shoot_more_backgrounds(out_dir, cfg, base, more)
    progress("interferents")
    files["interferents"], interferents = _shoot_interferents(out_dir, cfg, base, progress)
    progress("calibration board views")
    cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light="strong", seed=cfg.seed))
    files["calibration"] = _shoot_overhead_board(cell, out_dir, cfg) + _shoot_wrist_board(cell, out_dir, cfg)
    write_json_atomic(out_dir / "sim_truth.json", _truth(cell))
    manifest = _manifest(cell, cfg, {k: [str(Path(p).relative_to(out_dir)) for p in v] for k, v in files.items()})
    manifest["background_lights"] = background_lights  # light settings of the extra backgrounds
    manifest["interferents"] = interferents
    manifest["part_height_m"] = heights  # each part's height above the floor, lying flat (pose 0)
    write_json_atomic(out_dir / "manifest.json", manifest)
    return manifest


# ------------------------------------------------------- backgrounds under varied light, interferents

MAX_CLUTTER = 3  # the contaminated cell always draws at least three foreign objects
_LIGHT_STREAM = 0x6C696768  # "ligh": the extra backgrounds' lights have their own RNG stream
_CLUTTER_STREAM = 0x636C7574  # "clut"
_FAR_M = (100.0, 100.0, -100.0)  # where unused clutter geoms go: outside every camera's view


def background_light_names(cfg: PhotoSessionConfig) -> tuple[str, ...]:
    """Background names per camera: the requested lights, the other presets, then ``varied_NN``."""
    named = list(dict.fromkeys((*cfg.lights, *LIGHT_PRESETS)))[: max(cfg.backgrounds, len(cfg.lights))]
    extra = max(0, cfg.backgrounds - len(named))
    return (*named, *(f"varied_{k:02d}" for k in range(1, extra + 1)))


def interferent_part_names(cfg: PhotoSessionConfig) -> tuple[str, ...]:
    """The built-in parts photographed as interferents: those that are not targets, by name."""
    from binpick.cell.sim.parts.builtin import builtin_part_names

    return tuple(n for n in builtin_part_names() if n not in cfg.parts)[: cfg.interferent_parts]


def _apply_background_light(cell: SimCell, name: str, index: int, seed: int) -> dict:
    """A preset by its name; ``varied_NN``: a seeded draw of the random (mixed) light."""
    from binpick.cell.sim.lights import apply_light_preset

    rng = np.random.default_rng(np.random.SeedSequence([int(seed), _LIGHT_STREAM, index]))
    return apply_light_preset(cell.model, name if name in LIGHT_PRESETS else "mixed", rng)


def _shoot_more_backgrounds(out_dir: Path, cfg: PhotoSessionConfig, base: SimCellConfig,
                            names: tuple[str, ...]) -> tuple[list[str], dict]:
    """The empty bin under each light of ``names``: one cell, the light changed between shots (no rebuild)."""
    if not names:
        return [], {}
    cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light="strong", seed=cfg.seed,
                                       contamination=False))
    folder, written, lights = out_dir / "backgrounds", [], {}
    cell.home()
    for i, name in enumerate(names):
        lights[name] = _apply_background_light(cell, name, i, cfg.seed)
        written.append(_save(folder / "overhead" / f"{name}.png", cell.capture("overhead").rgb))
    cell.move_tool(_wrist_photo_pose(cell, cfg))
    for i, name in enumerate(names):
        _apply_background_light(cell, name, i, cfg.seed)
        for cam in BACKGROUND_CAMERAS[1:]:
            written.append(_save(folder / cam / f"{name}.png", cell.capture(cam).rgb))
    # The wrist pair also looks from over the bin's corners (walls, floor and arm in view), where the
    # servo starts when the first level is off; each light is shot there too.
    all_names = (*cfg.lights, *names)
    for k, offset in enumerate(_wrist_offsets(cell, cfg.wrist_positions), start=1):
        cell.move_tool(_wrist_photo_pose(cell, cfg, offset))
        for i, name in enumerate(all_names):
            _apply_background_light(cell, name, i - len(cfg.lights) if name in names else 0, cfg.seed)
            for cam in BACKGROUND_CAMERAS[1:]:
                written.append(_save(folder / cam / f"{name}@pos{k}.png", cell.capture(cam).rgb))
    cell.home()
    return written, lights


def _wrist_offsets(cell: SimCell, n: int) -> list[np.ndarray]:
    """Up to ``n - 1`` wrist photo offsets from the bin centre, over a 3 × 3 grid reaching 55 % of the
    way to the walls: corners first, then edge middles (the servo starts anywhere in the bin)."""
    half = np.asarray(cell.config.bin.inner_size_m) / 2 * 0.55
    grid = ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 0), (0, 1), (-1, 0), (0, -1))
    return [np.array(g, float) * half for g in grid][: max(n - 1, 0)]


def _shoot_interferents(out_dir: Path, cfg: PhotoSessionConfig, base: SimCellConfig,
                        progress: Callable[[str], None]) -> tuple[list[str], dict]:
    """Each non-target object alone in the empty bin, under the first light, like a part photo."""
    light = cfg.lights[0]
    pattern = "{camera}_" + f"{light}.png"
    written, info = [], {}
    for name in interferent_part_names(cfg):
        progress(f"interferent {name}")
        cell = SimCell(dataclasses.replace(base, n_parts=1, parts=(name,), light=light, seed=cfg.seed,
                                           contamination=False))
        cell.place_part(1, cell.config.bin.center_xy_m)
        written += _shoot_scene(cell, out_dir / "interferents" / name, pattern, cfg)
        info[name] = {"kind": "part", "part": name, "light": light}
    if cfg.clutter:
        progress("clutter interferents")
        cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light=light, seed=cfg.seed,
                                           contamination=True))
        objects = _clutter_objects(cell, cfg)
        cell.home()
        for name, show in objects:
            show()
            written.append(_save(out_dir / "interferents" / name / pattern.format(camera="overhead"),
                                 cell.capture("overhead").rgb))
        cell.move_tool(_wrist_photo_pose(cell, cfg))
        for name, show in objects:
            info[name] = {**show(), "light": light}
            for cam in BACKGROUND_CAMERAS[1:]:
                written.append(_save(out_dir / "interferents" / name / pattern.format(camera=cam),
                                     cell.capture(cam).rgb))
        cell.home()
    return written, info


def _clutter_objects(cell: SimCell, cfg: PhotoSessionConfig) -> list[tuple[str, Callable[[], dict]]]:
    """(name, show) per clutter object: ``show()`` parks every foreign geom and stain of the
    contaminated cell out of view but one, resized (8–28 mm, large enough to cut out) and laid at
    the bin centre, and returns its description."""
    import mujoco

    m = cell.model
    names = [m.geom(i).name for i in range(m.ngeom)]
    foreign = [i for i, n in enumerate(names) if n.startswith("foreign_")]
    hidden = foreign + [i for i, n in enumerate(names) if n.startswith("stain_")]
    m.geom_sameframe[hidden] = 0  # else MuJoCo ignores geom_pos of a geom compiled as "same frame as its body"
    rng = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), _CLUTTER_STREAM]))
    b = cell.config.bin
    kinds = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
             int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule"}
    objects = []
    for k, gid in enumerate(foreign[: cfg.clutter]):
        size = rng.uniform(0.004, 0.014, 3)
        kind = kinds.get(int(m.geom_type[gid]), "box")
        size[0] = max(size[0], 0.006) if kind != "box" else size[0]
        # a box rests on its face; a sphere, or a cylinder / capsule lying on its side, on its radius
        z = b.floor_thickness_m + (size[2] if kind == "box" else size[0])
        pos = np.array([b.center_xy_m[0], b.center_xy_m[1], z])
        rgba = m.geom_rgba[gid].copy()

        def show(gid=gid, size=size, pos=pos, kind=kind, rgba=rgba) -> dict:
            for g in hidden:
                m.geom_pos[g] = _FAR_M
            m.geom_size[gid] = size
            m.geom_pos[gid] = pos
            # A sleeping (static) body's geoms keep their last pose: recompute them once awake.
            flags = int(m.opt.enableflags)
            m.opt.enableflags = flags & ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
            try:
                mujoco.mj_forward(m, cell.data)
            finally:
                m.opt.enableflags = flags
            return {"kind": "clutter", "shape": kind, "size_m": [float(v) for v in size],
                    "rgba": [float(v) for v in rgba]}

        objects.append((f"clutter_{k + 1:02d}", show))
    return objects


def _resting_orientations(n: int, seed: int) -> list[np.ndarray | None]:
    """``n`` part orientations: None (flat, z up) first, then seeded random unit quaternions (wxyz)."""
    rng = np.random.default_rng([seed, 77])
    out: list[np.ndarray | None] = [None]
    for _ in range(max(n, 1) - 1):
        q = rng.normal(size=4)
        out.append(q / np.linalg.norm(q))
    return out


def _wrist_photo_pose(cell: SimCell, cfg: PhotoSessionConfig, offset_xy_m: np.ndarray | None = None) -> np.ndarray:
    grasp_z = cell.config.bin.floor_thickness_m
    xy = np.asarray(cell.config.bin.center_xy_m) + (0.0 if offset_xy_m is None else offset_xy_m)
    return make_T(R_TOOL_DOWN, np.r_[xy, grasp_z + cfg.wrist_height_m])


def _shoot_scene(cell: SimCell, folder: Path, pattern: str, cfg: PhotoSessionConfig) -> list[str]:
    """Overhead with the robot at home, then the wrist pair from the standard photo pose."""
    written = []
    cell.home()
    written.append(_save(folder / pattern.format(camera="overhead"), cell.capture("overhead").rgb))
    cell.move_tool(_wrist_photo_pose(cell, cfg))
    for cam in BACKGROUND_CAMERAS[1:]:
        written.append(_save(folder / pattern.format(camera=cam), cell.capture(cam).rgb))
    cell.home()
    return written


def _shoot_overhead_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    rng = np.random.default_rng(cfg.seed)
    b = cell.config.bin
    written = []
    cell.home()
    for _ in range(10 * cfg.board_views):  # only one pose in three or four keeps the whole board in view
        if len(written) >= cfg.board_views:
            break
        tilt_axis = np.r_[rng.normal(size=2), 0.0]
        R = rotation_about_axis(tilt_axis, rng.uniform(0.15, 0.8)) @ rotation_about_axis(
            np.array([0.0, 0.0, 1.0]), rng.uniform(-np.pi, np.pi))
        p = np.array([b.center_xy_m[0] + rng.uniform(-0.24, 0.24), b.center_xy_m[1] + rng.uniform(-0.17, 0.17),
                      rng.uniform(0.05, 0.45)])
        cell.show_board(make_T(R, p))
        rgb = cell.capture("overhead").rgb
        if cell.board_unobstructed("overhead") and board_visible(rgb, cell_board()):  # shots a user keeps
            written.append(_save(out_dir / "calibration" / "overhead" / f"view_{len(written):02d}.png", rgb))
    cell.show_board(None)
    return written


def _shoot_wrist_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    """Board flat on the bin floor; the tool looks at it from varied tilts and heights."""
    rng = np.random.default_rng(cfg.seed + 1)
    b = cell.config.bin
    board_xy = np.asarray(b.center_xy_m)
    cell.show_board(make_T(np.eye(3), np.r_[board_xy, b.floor_thickness_m + BOARD_THICKNESS_M]))
    folder = out_dir / "calibration" / "wrist"
    written, poses = [], []
    cell.home()
    # The board must lie on the off-axis camera's side of the rod (tool y): seen from
    # the other side, the rod stands between that camera and the board.
    y_off = float(np.mean([cell.T_tool_camera(c)[1, 3] for c in WRIST_CAMERAS]))
    for _ in range(10 * cfg.board_views):
        if len(poses) >= cfg.board_views:
            break
        # Hand-eye calibration needs rotations about different axes: tilt up to 40°
        # in any direction and turn the tool about its axis by up to ±70°.
        height = rng.uniform(0.22, 0.42)
        tilt = rotation_about_axis(np.r_[rng.normal(size=2), 0.0], rng.uniform(0.2, 0.85))
        yaw = rotation_about_axis(np.array([0.0, 0.0, 1.0]), rng.uniform(-1.2, 1.2))
        R = tilt @ R_TOOL_DOWN @ yaw
        # Look past the suction rod, which hides the middle of both stereo images:
        # aim beside the board so that it lies off the tool's y = 0 line, at tool
        # y = -sign·offset, on the side of the cameras' mean y offset.
        sign = -np.sign(y_off) if abs(y_off) > 1e-6 else rng.choice([-1.0, 1.0])
        side = R[:, 1] * sign * rng.uniform(0.06, 0.14)
        target = np.r_[board_xy, b.floor_thickness_m] + side
        p = target - R[:, 2] * height  # look at the aim point from `height` along the tool axis
        T = cell.reachable_tool_pose(make_T(R, p), yaw_search=False)
        if T is None:
            continue
        try:
            cell.move_tool(T, 0.6)
        except CellError:  # no joint path from the last view: start the next one from home
            cell.home()
            continue
        # Every wrist camera's photo of the view is used (stereo, hand-eye of each camera):
        # keep the view only when the whole board is clear in all of them.
        if not all(cell.board_unobstructed(c) for c in WRIST_CAMERAS):
            continue  # the suction rod hides part of the board: a user would not keep this shot
        images = {cam: cell.capture(cam).rgb for cam in WRIST_CAMERAS}
        if not all(board_visible(images[c], cell_board()) for c in WRIST_CAMERAS):
            continue
        i = len(poses)
        poses.append(cell.tool_pose().tolist())
        for cam, rgb in images.items():
            written.append(_save(folder / f"view_{i:02d}_{cam}.png", rgb))
    write_json_atomic(folder / "tool_poses.json", {"T_base_tool": poses})
    cell.home()
    cell.show_board(None)
    return written


def cell_board() -> BoardSpec:
    return BoardSpec()


def board_visible(rgb: np.ndarray, board: BoardSpec) -> bool:
    """Whether OpenCV finds every inner corner of the board in the image."""
    import cv2

    found, _ = cv2.findChessboardCornersSB(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), (board.cols, board.rows))
    return bool(found)


def _truth(cell: SimCell) -> dict:
    truth = {"cameras": {n: s.intrinsics.to_dict() for n, s in cell.setups.items()}}
    truth["T_tool_camera"] = {cam: cell.T_tool_camera(cam).tolist() for cam in WRIST_CAMERAS}
    left, right = (np.asarray(truth["T_tool_camera"][c])[:3, 3] for c in ("wrist_left", "wrist_right"))
    truth["stereo_baseline_m"] = float(np.linalg.norm(right - left))
    return truth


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


def _save(path: Path, rgb: np.ndarray) -> str:
    write_png_atomic(path, rgb)
    return str(path)
