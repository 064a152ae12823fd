"""Seed 001's training data gathered in the cell (§4.1, §4.2 Training, §4.3, §6.1).

The thesis placed a part, moved the gripper camera to random poses above it,
and logged both poses with each image (the part pose found by touching it with
the gripper). Here the cell's ground truth replaces the logging: the part pose
is set exactly (:func:`binpick.cell.sim.staging.pose_part`) and the arm is put
where the ``wrist_center`` camera (the ring-lit one, the thesis's LED camera)
has the drawn pose (:func:`binpick.cell.sim.staging.teleport_tool`: one IK
solve, no simulated move).

Three datasets, each a folder the shared trainer reads (``manifest.json`` with
``"complete": true`` and a ``"fingerprint"``, ``labels.jsonl`` with ``"file"``
per sample). Every random draw is seeded per sample, so the same seed gives the
same bytes and a rerun into the same folder resumes where it stopped.

**Pose dataset** (:func:`capture_pose_dataset`, the normal and position CNNs)::

    images/NNNNNN.png     64×64 RGB patch of the detection box
    frames/NNNNNN.png     the whole 640×480 frame (``save_frames``)
    labels/NNNNNN.json    the sample's label line, written last (resume marker)
    labels.jsonl, manifest.json, fingerprint.json

Label fields: ``normal`` (3,) the part normal in the camera frame (eq 4.3–4.6);
``position`` (3,) the thesis's coefficients ``(k_d m·px, x_bo px, y_bo px)``
(eq 4.19–4.20); ``box_px`` the (square) box the patch shows, ``p_camera_m``
the part origin in the camera frame, ``T_base_camera``, ``T_base_part``,
``intrinsics`` and how the shot was drawn. The part "origin" of the position
labels is the centre of the part's top face (``grasp_point_part_m``): the
point the gripper's pads touch and the controller aligns with (Alg. 5), not
the solid's centre of mass, which lies inside it.

**Occlusion dataset** (:func:`binpick.synth.scan_captures.capture_occlusion_dataset`): cluttered bins seen
from scan poses; every pair of close detections (eq 4.21) gives a 32×32 patch
(:func:`binpick.perception.occlusion_pairs.pair_patch`, A on the left) labelled
``left`` / ``right`` / ``same`` from the cell's occlusion relations
(``SimCell.visibility(...).occluded_by``) instead of by hand.

**Detector samples** (:func:`binpick.synth.scan_captures.capture_detector_samples`): 64×64 positives cut
from unoccluded parts' truth boxes in cluttered bins, and negatives: the same
views with every part taken out of the bin (the parts "masked out" by the
simulator, so the background is exactly what was behind them), plus the scene
frames and truth boxes for precision/recall on held-out scenes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.cell.sim.config import LIGHT_PRESETS, SimCellConfig
from binpick.errors import CellError, ConfigError, DatasetError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays, project_points
from binpick.geometry.transforms import (
    R_align_z,
    invert_T,
    make_T,
    rotation_about_axis,
    transform_points,
)
from binpick.perception.pose_estimate import crop_box_patch, square_box
from binpick.perception.pose_labels import (
    part_in_camera,
    part_normal_in_camera,
    position_coefficients,
)
from binpick.synth.writer import label_line

__all__ = [
    "CAMERA",
    "DEFAULT_PART",
    "PoseCaptureConfig",
    "camera_pose_for_pixel",
    "capture_pose_dataset",
    "grasp_point_part",
    "jitter_box",
    "mask_box",
    "pose_cell_config",
    "resting_pose",
    "view_rotation",
]

DEFAULT_PART = "octagonal_prism"
"""The recipe's part. The thesis's strut bracket is a rotationally symmetric disc with a flat top
(§3: 5 degrees of freedom, the orientation given by the normal alone). Of the cell's built-in parts
the octagonal prism is the one counted as symmetric about z (``PartGeometry.symmetric_about_z``),
with a flat top that the cup grips; its 8-fold symmetry also contains every rotation by 90° and
every mirror of the 8-fold augmentation, which map it onto itself exactly (a solid of revolution
would be needed otherwise). The cuboid, cube, bracket and hinge plate are not symmetric about z,
so their normal alone would not fix their pose."""

CAMERA = "wrist_center"
"""The camera of seed 001: on the gripper, with the ring light (the thesis's LEDs)."""

FORMAT_POSE = "binpick-pose-captures/1"
_POSE_STREAM = 0x706F7365  # "pose"
Say = Callable[[str], None]


# ----------------------------------------------------------------------------- configuration


def _check_range(name: str, lo_hi: tuple[float, float], low: float, high: float) -> None:
    lo, hi = lo_hi
    if not (low <= lo <= hi <= high):
        raise ConfigError(f"{name} must be (low, high) with {low} <= low <= high <= {high}, got {lo_hi}")


def _check_lights(lights: tuple[str, ...]) -> None:
    if not lights:
        raise ConfigError("at least one light preset is needed (e.g. strong)")
    for light in lights:
        if light not in LIGHT_PRESETS:
            raise UnknownNameError("light preset", light, LIGHT_PRESETS)


@dataclass(frozen=True)
class PoseCaptureConfig:
    """How the pose dataset is gathered (thesis §6.1: 1,726 images, camera tilted up to 45°).

    Attributes:
        n_samples: images (thesis: 1,726); more is one flag.
        views_per_placement: camera poses per placement of the part (each placement: a new
            position, yaw, inclination and light).
        max_incline_deg: largest inclination of the part's normal from vertical (thesis: 29°); the
            part rests on its lowest point, as if propped by something under it (not simulated).
        flat_fraction: share of the placements lying flat (inclination 0).
        neighbours: other parts of the same kind lying flat around the part, drawn per placement
            (inclusive): in a bin the patch shows neighbours, and a network that saw the part alone
            reads their edges as its own (a leaning part's depth came out 78 mm off amid two
            neighbours, 3.5 mm with them taken away).
        prop_share: share of the inclined placements whose raised side rests over one of them
            (the rest are propped by nothing visible).
        placement_half_range_m: the part's centre is drawn within ± this of the bin centre (x, y).
        distance_m: depth of the part origin in the camera (its camera z), metres.
        max_tilt_deg: largest angle between the camera's optical axis and the part's normal (reversed):
            "captured at various angles (with the rotation angle up to 45 degrees)".
        image_region: the part origin's pixel is drawn uniformly over this central share of the image
            (then the view is kept only if the part is wholly in view and not hidden by the tool).
        min_visible_fraction: visible pixels / pixels the part would cover without the robot in front.
        edge_margin_px: the part's pixels must stay this far from the image border.
        min_camera_clearance_m: the camera stays this far above the bin's walls (no wall in between).
        box_source: ``"truth"``: the box around the part's true instance mask (default: exact labels
            for every sample and no trained detector needed first; the jitter gives the boxes the
            spread a detector's have). ``"hog"``: the HOG detection that best overlaps that box
            (needs ``detector``; views without one at IoU ≥ 0.5 are redrawn).
        detector: a saved HOG detector (``box_source="hog"``).
        box_scale: side of the square box over the larger side of the mask's bounding box.
        box_jitter_scale: the box side is multiplied by a factor drawn log-uniformly in
            ``[1/(1+j), 1+j]`` (truth boxes). The HOG detector's boxes measured against these truth
            boxes on held-out scenes: side ratio 0.88–1.16, centre off by up to 0.09 of the side
            (5th–95th percentiles), so the CNNs must have seen that spread.
        box_jitter_shift: the box centre moves by up to this share of its side in x and y.
        patch_px: side of the stored patch (the CNN input, 64).
        lights: light presets cycled over the placements (the ring light is always on).
        save_frames: also store the whole frames (for detector-in-the-loop evaluation).
        max_attempts: views drawn per sample before giving up.
        seed: every draw derives from it.
    """

    n_samples: int = 1726
    views_per_placement: int = 8
    max_incline_deg: float = 29.0
    flat_fraction: float = 0.25
    neighbours: tuple[int, int] = (0, 4)
    prop_share: float = 0.5
    placement_half_range_m: tuple[float, float] = (0.08, 0.06)
    distance_m: tuple[float, float] = (0.25, 0.6)
    max_tilt_deg: float = 45.0
    image_region: float = 0.7
    min_visible_fraction: float = 0.98
    edge_margin_px: int = 4
    min_camera_clearance_m: float = 0.03
    box_source: str = "truth"
    detector: str | None = None
    box_scale: float = 1.1
    box_jitter_scale: float = 0.2
    box_jitter_shift: float = 0.1
    patch_px: int = 64
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    save_frames: bool = False
    max_attempts: int = 200
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("n_samples", "views_per_placement", "patch_px", "max_attempts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"pose capture {name} must be a positive integer, got {v!r}")
        if not 0.0 <= self.max_incline_deg < 90.0:
            raise ConfigError(f"max_incline_deg must be in [0, 90), got {self.max_incline_deg}")
        if not 0.0 <= self.max_tilt_deg < 80.0:
            raise ConfigError(f"max_tilt_deg must be in [0, 80), got {self.max_tilt_deg}")
        if not 0.0 <= self.flat_fraction <= 1.0 or not 0.0 <= self.prop_share <= 1.0:
            raise ConfigError(f"flat_fraction and prop_share must be in [0, 1], got {self.flat_fraction}, "
                              f"{self.prop_share}")
        _check_range("neighbours", self.neighbours, 0, 12)
        _check_range("distance_m", self.distance_m, 0.05, 2.0)
        if not 0.0 < self.image_region <= 1.0:
            raise ConfigError(f"image_region must be in (0, 1], got {self.image_region}")
        if not 0.0 < self.min_visible_fraction <= 1.0:
            raise ConfigError(f"min_visible_fraction must be in (0, 1], got {self.min_visible_fraction}")
        if self.box_source not in ("truth", "hog"):
            raise UnknownNameError("box source", self.box_source, ("truth", "hog"))
        if self.box_source == "hog" and not self.detector:
            raise ConfigError("box_source 'hog' needs detector: the path of a saved HOG detector "
                              "(binpick.perception.hog_detector.save_detector)")
        if not self.box_scale > 0 or self.box_jitter_scale < 0 or not 0 <= self.box_jitter_shift < 0.5:
            raise ConfigError(f"box_scale must be > 0, box_jitter_scale >= 0 and box_jitter_shift in [0, 0.5), got "
                              f"{self.box_scale}, {self.box_jitter_scale}, {self.box_jitter_shift}")
        _check_lights(self.lights)


def pose_cell_config(base: SimCellConfig | None = None, part: str = DEFAULT_PART, n_parts: int = 1) -> SimCellConfig:
    """The cell of the captures: ``base`` (default config) with ``parts = (part,)`` and ``n_parts``."""
    return dataclasses.replace(base or SimCellConfig(), parts=(part,), n_parts=n_parts)


# ----------------------------------------------------------------------------- pure geometry


def mask_box(mask: np.ndarray) -> np.ndarray | None:
    """``(4,)`` ``(x, y, w, h)`` pixel bounding box of a boolean ``(H, W)`` mask, None when empty."""
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return None
    return np.array([cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1], float)


def jitter_box(box: np.ndarray, rng: np.random.Generator, scale: float, shift: float) -> np.ndarray:
    """A square box with its side times ``exp(U(-ln(1+scale), ln(1+scale)))`` and its centre moved by
    ``U(-shift, shift)`` of the side in x and y (pixels; ``box`` square)."""
    x, y, w, h = np.asarray(box, np.float64)
    s = w * float(np.exp(rng.uniform(-np.log1p(scale), np.log1p(scale)))) if scale > 0 else w
    c = np.array([x + w / 2.0, y + h / 2.0]) + rng.uniform(-shift, shift, 2) * s
    return np.array([c[0] - s / 2.0, c[1] - s / 2.0, s, s])


def grasp_point_part(vertices: np.ndarray) -> np.ndarray:
    """``(3,)`` centre of the part's top face in the part frame: ``(0, 0, max z)`` of its mesh (metres)."""
    return np.array([0.0, 0.0, float(np.asarray(vertices)[:, 2].max())])


def resting_pose(vertices: np.ndarray, R: np.ndarray, xy_m: tuple[float, float] | np.ndarray,
                 floor_z_m: float) -> np.ndarray:
    """``(4, 4)`` part pose with rotation ``R``, centre over ``xy_m``, its lowest vertex on the floor."""
    lowest = float((np.asarray(vertices) @ np.asarray(R).T)[:, 2].min())
    return make_T(R, np.array([xy_m[0], xy_m[1], floor_z_m - lowest]))


def view_rotation(normal_base: np.ndarray, tilt_rad: float, azimuth_rad: float, roll_rad: float) -> np.ndarray:
    """``(3, 3)`` camera orientation (OpenCV axes, base frame) whose optical axis makes ``tilt_rad``
    with ``-normal_base`` (the direction looking down onto the part), turned about ``-normal`` by
    ``azimuth_rad``, and rolled about the optical axis by ``roll_rad``."""
    R_n = R_align_z(-np.asarray(normal_base, np.float64))
    z = R_n @ np.array([np.sin(tilt_rad) * np.cos(azimuth_rad), np.sin(tilt_rad) * np.sin(azimuth_rad),
                        np.cos(tilt_rad)])
    return R_align_z(z, roll_rad)


def camera_pose_for_pixel(R_base_camera: np.ndarray, point_base: np.ndarray, uv_px: np.ndarray,
                          depth_m: float, intr: CameraIntrinsics) -> np.ndarray:
    """``(4, 4)`` camera pose with orientation ``R_base_camera`` that sees ``point_base`` at pixel ``uv_px``
    (distorted image) at depth ``depth_m`` (its camera z)."""
    ray = pixels_to_rays(np.asarray(uv_px, np.float64).reshape(1, 2), intr)[0]
    return make_T(R_base_camera, np.asarray(point_base, np.float64) - R_base_camera @ (ray * depth_m))


def _fingerprint(record: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _claim(out: Path, fingerprint: str, subdirs: tuple[str, ...]) -> None:
    f = out / "fingerprint.json"
    if f.is_file() and json.loads(f.read_text()).get("fingerprint") != fingerprint:
        raise DatasetError(f"{out} holds captures of another configuration: use a new folder or delete it")
    for sub in subdirs:
        (out / sub).mkdir(parents=True, exist_ok=True)
    write_json_atomic(f, {"fingerprint": fingerprint})


def _intrinsics_dict(intr: CameraIntrinsics) -> dict[str, Any]:
    return {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy, "cx": intr.cx,
            "cy": intr.cy, "dist": list(intr.dist)}


def _r(a: np.ndarray, digits: int = 9) -> list:
    return np.round(np.asarray(a, np.float64), digits).tolist()


def _apply_light(cell, light: str, seed_seq: list[int]) -> None:
    from binpick.cell.sim.lights import apply_light_preset

    apply_light_preset(cell.model, light, np.random.default_rng(np.random.SeedSequence(seed_seq)))


def _teleport_camera(cell, T_base_camera: np.ndarray, T_tool_camera: np.ndarray) -> bool:
    from binpick.cell.sim.staging import teleport_tool

    return teleport_tool(cell, T_base_camera @ invert_T(T_tool_camera)) is not None


# ----------------------------------------------------------------------------- pose dataset


@dataclass(frozen=True, eq=False)
class _Placement:
    index: int
    T_base_part: np.ndarray
    incline_deg: float
    light: str


def capture_pose_dataset(out_dir: Path, cfg: PoseCaptureConfig = PoseCaptureConfig(),
                         cell_cfg: SimCellConfig | None = None, part: str = DEFAULT_PART,
                         say: Say = lambda _m: None, progress: Callable[[int, int], None] | None = None) -> Path:
    """Capture the pose dataset of the normal and position CNNs into ``out_dir``; returns it (resumable).

    Args:
        out_dir: dataset folder (created; a partial run of the same configuration resumes).
        cfg: what to capture.
        cell_cfg: the cell (default :class:`SimCellConfig`); its parts and part count are replaced by
            one ``part``.
        part: the part to capture (built-in name or mesh path).
        say, progress: messages; ``progress(done, total)`` after each sample.

    Raises:
        DatasetError: ``out_dir`` holds captures of another configuration.
        CellError: no usable view found for a sample within ``cfg.max_attempts`` draws.
    """
    from binpick.cell.sim.cell import SimCell

    out = Path(out_dir)
    ccfg = pose_cell_config(cell_cfg, part, 1 + cfg.neighbours[1])
    record = {"format": FORMAT_POSE, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": ccfg.to_dict(), "camera": CAMERA}
    fingerprint = _fingerprint(record)
    _claim(out, fingerprint, ("images", "labels") + (("frames",) if cfg.save_frames else ()))
    detector = None
    if cfg.box_source == "hog":
        from binpick.perception.hog_detector import load_detector

        detector = load_detector(Path(cfg.detector))
    cell, staged = None, None
    for i in range(cfg.n_samples):
        if not (out / "labels" / f"{i:06d}.json").is_file():
            if cell is None:
                cell = SimCell(ccfg)
            p, v = divmod(i, cfg.views_per_placement)
            if staged is None or staged.index != p:
                staged = _stage_placement(cell, cfg, p)
            _capture_pose_sample(out, i, cell, cfg, staged, v, detector)
        if progress:
            progress(i + 1, cfg.n_samples)
    labels = [json.loads((out / "labels" / f"{i:06d}.json").read_text()) for i in range(cfg.n_samples)]
    write_bytes_atomic(out / "labels.jsonl", b"".join(label_line(lb) for lb in labels))
    from binpick.cell.sim.parts import load_part

    part_geo = load_part(part, cup_radius_m=ccfg.tool.cup_radius_m)
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fingerprint, "complete": True, "n_samples": cfg.n_samples, "kind": "pose",
        "part": part_geo.name, "grasp_point_part_m": grasp_point_part(part_geo.visual_vertices).tolist(),
        "label_fields": {"normal": "part normal, camera frame (eq 4.6)",
                         "position": "k_d m*px, x_bo px, y_bo px (eq 4.19-4.20; box frame: bottom-left, y up)",
                         "box_px": "x, y, w, h of the square box the patch shows",
                         "p_camera_m": "part origin (top-face centre), camera frame"}})
    say(f"{cfg.n_samples} pose samples in {out}")
    return out


def _stage_placement(cell, cfg: PoseCaptureConfig, p: int) -> _Placement:
    """Put the part at placement ``p``'s drawn pose, its neighbours around it, and set the light (a
    function of ``(seed, p)`` only)."""
    from binpick.cell.sim.staging import pose_part

    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _POSE_STREAM, p]))
    b = cell.config.bin
    geo = cell.part_types[cell.part_kind[1]]
    flat = rng.random() < cfg.flat_fraction
    incline = 0.0 if flat else float(rng.uniform(0.0, np.radians(cfg.max_incline_deg)))
    a = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(a), np.sin(a), 0.0])
    yaw = rng.uniform(-np.pi, np.pi)
    R = rotation_about_axis(axis, incline) @ rotation_about_axis(np.array([0.0, 0.0, 1.0]), yaw)
    hr = cfg.placement_half_range_m
    xy = np.asarray(b.center_xy_m) + rng.uniform(-1, 1, 2) * np.asarray(hr)
    T = resting_pose(geo.visual_vertices, R, xy, b.floor_thickness_m)
    pose_part(cell, 1, T)
    _stage_neighbours(cell, cfg, rng, T, prop=not flat and rng.random() < cfg.prop_share)
    light = cfg.lights[p % len(cfg.lights)]
    _apply_light(cell, light, [cfg.seed, _POSE_STREAM, p, 1])
    return _Placement(p, T, float(np.degrees(incline)), light)


def _stage_neighbours(cell, cfg: PoseCaptureConfig, rng: np.random.Generator, T_part: np.ndarray,
                      prop: bool) -> None:
    """Lay a drawn number of the other parts flat around part 1 (each clear of the others' footprints
    and of part 1's, inside the bin), the first under part 1's raised side when ``prop``; park the rest."""
    from binpick.cell.sim.staging import park_part, pose_part

    ids = [pid for pid in cell.index.part_ids if pid != 1]
    n = int(rng.integers(cfg.neighbours[0], cfg.neighbours[1] + 1)) if ids else 0
    b = cell.config.bin
    verts = cell.part_types[cell.part_kind[1]].visual_vertices
    radius = float(np.linalg.norm(verts[:, :2], axis=1).max())
    half = np.asarray(b.inner_size_m) / 2.0 - radius
    target = transform_points(T_part, verts)
    taken = [T_part[:2, 3]]
    placed = 0
    for k in range(n):
        for _ in range(30):
            if prop and k == 0:  # under the raised side: opposite to where the top face leans
                lean = T_part[:2, 2]
                d = -lean / np.linalg.norm(lean) if np.linalg.norm(lean) > 1e-6 else np.array([1.0, 0.0])
                xy = T_part[:2, 3] + d * rng.uniform(1.2, 2.0) * radius
            else:
                a = rng.uniform(0, 2 * np.pi)
                xy = T_part[:2, 3] + rng.uniform(2.05, 3.0) * radius * np.array([np.cos(a), np.sin(a)])
            R = rotation_about_axis(np.array([0.0, 0.0, 1.0]), rng.uniform(-np.pi, np.pi))
            T = resting_pose(verts, R, xy, b.floor_thickness_m)
            clear = all(np.linalg.norm(xy - q) >= 2.05 * radius for q in taken[1:]) and \
                np.all(np.abs(xy - np.asarray(b.center_xy_m)) <= half) and _below(target, T, verts, radius)
            if clear:
                pose_part(cell, ids[placed], T)
                taken.append(xy)
                placed += 1
                break
    for pid in ids[placed:]:
        park_part(cell, pid)


def _below(target_vertices: np.ndarray, T_other: np.ndarray, vertices: np.ndarray, radius: float) -> bool:
    """Whether the part at ``T_other`` (flat) stays under the target's mesh: every target vertex over its
    footprint (within ``radius`` in xy) is above its top (a coarse no-intersection test, metres)."""
    top = float(transform_points(T_other, vertices)[:, 2].max())
    over = np.linalg.norm(target_vertices[:, :2] - T_other[:2, 3], axis=1) < radius
    return bool(np.all(target_vertices[over, 2] > top + 0.001))


def _capture_pose_sample(out: Path, i: int, cell, cfg: PoseCaptureConfig, placement: _Placement, v: int,
                         detector) -> None:
    from binpick.cell.sim.staging import reseed_sensor_noise

    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, _POSE_STREAM, placement.index, 1000 + v]))
    setup = cell.setups[CAMERA]
    intr = setup.intrinsics
    geo = cell.part_types[cell.part_kind[1]]
    T_part = placement.T_base_part
    grasp = grasp_point_part(geo.visual_vertices)
    grasp_base = transform_points(T_part, grasp[None])[0]
    normal_base = T_part[:3, 2]
    T_tool_camera = cell.T_tool_camera(CAMERA)
    wall_top = cell.config.bin.floor_thickness_m + cell.config.bin.wall_height_m
    for _attempt in range(cfg.max_attempts):
        tilt = float(np.arccos(rng.uniform(np.cos(np.radians(cfg.max_tilt_deg)), 1.0)))
        R = view_rotation(normal_base, tilt, rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi))
        margin = (1.0 - cfg.image_region) / 2.0
        uv = np.array([rng.uniform(margin, 1 - margin) * intr.width, rng.uniform(margin, 1 - margin) * intr.height])
        depth = float(rng.uniform(*cfg.distance_m))
        T_cam = camera_pose_for_pixel(R, grasp_base, uv, depth, intr)
        if T_cam[2, 3] < wall_top + cfg.min_camera_clearance_m:
            continue
        if not _teleport_camera(cell, T_cam, T_tool_camera):
            continue
        view = _check_view(cell, geo, T_part, cfg.min_visible_fraction, cfg.edge_margin_px)
        if view is None:
            continue
        box = square_box(view["mask_box"], cfg.box_scale)
        reseed_sensor_noise(cell, int(np.random.SeedSequence([cfg.seed, _POSE_STREAM, i]).generate_state(1)[0]))
        frame = cell.capture(CAMERA)
        if detector is not None:
            box = _hog_box(detector, frame.rgb, box)
            if box is None:
                continue
        elif cfg.box_jitter_scale > 0 or cfg.box_jitter_shift > 0:
            box = jitter_box(box, rng, cfg.box_jitter_scale, cfg.box_jitter_shift)
        patch, box = crop_box_patch(frame.rgb, box, cfg.patch_px)
        break
    else:
        raise CellError(f"no usable view of placement {placement.index} in {cfg.max_attempts} draws: widen "
                        "distance_m or max_tilt_deg, or lower min_visible_fraction")
    T_bc = np.asarray(frame.T_base_camera, np.float64)
    p_cam = transform_points(part_in_camera(T_bc, T_part), grasp[None])[0]
    normal = part_normal_in_camera(T_bc, T_part)
    coeff = position_coefficients(p_cam, intr, box)
    stem = f"{i:06d}"
    write_png_atomic(out / "images" / f"{stem}.png", patch)
    if cfg.save_frames:
        write_png_atomic(out / "frames" / f"{stem}.png", frame.rgb)
    label = {
        "file": f"images/{stem}.png", "normal": _r(normal), "position": _r(coeff), "box_px": _r(box),
        "mask_box_px": _r(view["mask_box"]), "p_camera_m": _r(p_cam), "T_base_camera": _r(T_bc),
        "T_base_part": _r(T_part), "intrinsics": _intrinsics_dict(intr), "grasp_point_part_m": _r(grasp),
        "depth_m": round(float(p_cam[2]), 9),
        "view_tilt_deg": round(float(np.degrees(np.arccos(np.clip(-normal[2], -1, 1)))), 6),
        "incline_deg": round(placement.incline_deg, 6), "light": placement.light, "placement": placement.index,
        "view": v, "visible_px": view["visible_px"], "box_source": cfg.box_source,
        **({"frame": f"frames/{stem}.png"} if cfg.save_frames else {}),
    }
    write_bytes_atomic(out / "labels" / f"{stem}.json", label_line(label))


def _check_view(cell, geo, T_part: np.ndarray, min_visible: float, margin: int) -> dict[str, Any] | None:
    """The part's true mask box if the part is wholly in view, away from the border, not hidden by the
    tool (instance render with and without the robot) and not cut by a wall (mask box ≈ the box of its
    projected mesh vertices); else None."""
    import mujoco

    mujoco.mj_forward(cell.model, cell.data)
    if len(cell.parts_in_bin()) > 1:  # neighbours may hide part of it too: render it alone
        vis, ids = cell.visibility(CAMERA)
        full, v = ids == 1, vis.get(1)
        if v is None or v.unoccluded_px < 100 or v.visible_fraction < min_visible:
            return None
    else:
        full = cell.rig.instances(cell.data, CAMERA) == 1
        n_alone = int((cell.rig.instances(cell.data, CAMERA, hide_robot=True) == 1).sum())
        if n_alone < 100 or full.sum() < min_visible * n_alone:
            return None
    box = mask_box(full)
    H, W = full.shape
    x, y, w, h = box
    if x < margin or y < margin or x + w > W - margin or y + h > H - margin:
        return None
    T_cam = cell.rig.T_world_camera(cell.data, CAMERA)
    pts = transform_points(invert_T(T_cam) @ T_part, geo.visual_vertices)
    if pts[:, 2].min() <= 0.01:
        return None
    uv = project_points(pts, cell.setups[CAMERA].intrinsics)
    proj = np.array([uv[:, 0].min(), uv[:, 1].min(), np.ptp(uv[:, 0]), np.ptp(uv[:, 1])])
    if max(abs(proj[2] - w), abs(proj[3] - h)) > 0.1 * max(w, h) + 3:  # a wall or the tool cuts the silhouette
        return None
    return {"mask_box": box, "visible_px": int(full.sum())}


def _hog_box(detector, rgb: np.ndarray, truth_box: np.ndarray) -> np.ndarray | None:
    from binpick.perception.hog_detector import box_iou, detect

    det = detect(detector, rgb)
    if not len(det.boxes):
        return None
    iou = box_iou(det.boxes, truth_box[None])[:, 0]
    k = int(np.argmax(iou))
    return square_box(det.boxes[k]) if iou[k] >= 0.5 else None


# ----------------------------------------------------------------------------- cluttered scan views

