"""Seed 001's pose dataset gathered in the cell (§4.1, §4.2 Training, §6.1): the normal and position CNNs' data.

The thesis placed a part, moved the gripper camera to random poses above it,
and logged both poses with each image (the part pose found by touching it with
the gripper). Here the stager replaces the logging: the part pose is set
exactly (:meth:`~binpick.collect.stager.Stager.place_part`) and the arm is put
where the ``wrist_center`` camera (the ring-lit one, the thesis's LED camera)
has the drawn pose (:meth:`~binpick.collect.stager.Stager.pose_tool`: one IK
solve, no simulated move); the label source's instance renders check each view.

The folder, which the shared trainer reads (``manifest.json`` with
``"complete": true`` and a ``"fingerprint"``, ``labels.jsonl`` with ``"file"``
per sample)::

    images/NNNNNN.png     64×64 RGB patch of the detection box
    frames/NNNNNN.png     the whole 640×480 frame (``save_frames``)
    labels/NNNNNN.json    the sample's label line, written last (resume marker)
    labels.jsonl, manifest.json, fingerprint.json

Label fields: ``normal`` (3,) the part normal in the camera frame (eq 4.3–4.6);
``position`` (3,) the thesis's coefficients ``(k_d m·px, x_bo px, y_bo px)``
(eq 4.19–4.20); ``box_px`` the (square) box the patch shows, ``p_camera_m``
the part origin in the camera frame, ``T_base_camera``, ``T_base_part``,
``intrinsics`` and how the shot was drawn. The part "origin" of the position
labels is the centre of the part's top face (:func:`~binpick.collect.pose_staging.grasp_point_part`):
the point the gripper's pads touch and the controller aligns with (Alg. 5), not
the solid's centre of mass, which lies inside it.

Every random draw is seeded per sample, so the same seed gives the same bytes
and a rerun into the same folder resumes where it stopped. The occlusion pairs
and detector samples of the same recipe: :mod:`binpick.collect.occlusion_captures`,
:mod:`binpick.collect.detector_captures`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from binpick import __version__
from binpick.atomic_io import write_bytes_atomic, write_json_atomic, write_png_atomic
from binpick.cell.interface import Frame
from binpick.collect.labels import LabelSource
from binpick.collect.pose_config import CAMERA, DEFAULT_PART, PoseCaptureConfig
from binpick.collect.pose_staging import (
    POSE_STREAM,
    Placement,
    PoseScene,
    grasp_point_part,
    stage_placement,
)
from binpick.collect.pose_views import (
    PartView,
    camera_pose_for_pixel,
    check_view,
    hog_box,
    jitter_box,
    pose_camera,
    tool_camera,
    view_rotation,
)
from binpick.collect.records import (
    Progress,
    Say,
    cell_record,
    check_lights,
    claim_folder,
    fingerprint,
    intrinsics_dict,
    rounded,
)
from binpick.collect.stager import Stager
from binpick.collect.workcell import Workcell
from binpick.errors import CellError, ConfigError
from binpick.geometry.transforms import transform_points
from binpick.perception.pose_estimate import crop_box_patch, square_box
from binpick.perception.pose_labels import (
    part_in_camera,
    part_normal_in_camera,
    position_coefficients,
)
from binpick.synth.writer import label_line

__all__ = ["CAMERA", "DEFAULT_PART", "FORMAT_POSE", "PoseCaptureConfig", "capture_pose_dataset"]

FORMAT_POSE = "binpick-pose-captures/1"
_LABEL_FIELDS = {"normal": "part normal, camera frame (eq 4.6)",
                 "position": "k_d m*px, x_bo px, y_bo px (eq 4.19-4.20; box frame: bottom-left, y up)",
                 "box_px": "x, y, w, h of the square box the patch shows",
                 "p_camera_m": "part origin (top-face centre), camera frame"}


def capture_pose_dataset(out_dir: Path, workcell: Workcell, cfg: PoseCaptureConfig = PoseCaptureConfig(),
                         say: Say = lambda _m: None, progress: Progress | None = None) -> Path:
    """Capture the pose dataset of the normal and position CNNs into ``out_dir``; returns it (resumable).

    Args:
        out_dir: dataset folder (created; a partial run of the same configuration resumes).
        workcell: the cell, with a stager and labels; its scenes must be of one part type (the part
            and its neighbours), e.g. the simulator's cell of ``parts = (part,)``. Its scene is replaced
            by ``1 + cfg.neighbours[1]`` parts.
        cfg: what to capture.
        say, progress: messages; ``progress(done, total)`` after each sample.

    Raises:
        ConfigError: no stager or labels, a scene of several part types, a light the stager lacks.
        DatasetError: ``out_dir`` holds captures of another configuration.
        CellError: no usable view found for a sample within ``cfg.max_attempts`` draws.
    """
    what = "capturing the pose dataset"
    stager, labels = workcell.need_stager(what), workcell.need_labels(what)
    check_lights(cfg.lights, stager.light_presets)
    out = Path(out_dir)
    record = {"format": FORMAT_POSE, "version": __version__, "capture": dataclasses.asdict(cfg),
              "cell": cell_record(workcell), "camera": CAMERA}
    fp = fingerprint(record)
    claim_folder(out, fp, ("images", "labels") + (("frames",) if cfg.save_frames else ()))
    detector = None
    if cfg.box_source == "hog":
        from binpick.perception.hog_detector import load_detector

        detector = load_detector(Path(cfg.detector))
    scene, staged = None, None
    for i in range(cfg.n_samples):
        if not (out / "labels" / f"{i:06d}.json").is_file():
            scene = scene or _new_scene(workcell, cfg)
            p, v = divmod(i, cfg.views_per_placement)
            if staged is None or staged.index != p:
                staged = stage_placement(stager, scene, cfg, p)
            _capture_pose_sample(out, i, workcell, scene, cfg, staged, v, detector)
        if progress:
            progress(i + 1, cfg.n_samples)
    scene = scene or _new_scene(workcell, cfg)  # (a finished folder: for the part's name and top face)
    lines = [json.loads((out / "labels" / f"{i:06d}.json").read_text()) for i in range(cfg.n_samples)]
    write_bytes_atomic(out / "labels.jsonl", b"".join(label_line(lb) for lb in lines))
    write_json_atomic(out / "manifest.json", {
        **record, "fingerprint": fp, "complete": True, "n_samples": cfg.n_samples, "kind": "pose",
        "part": _part_name(labels, scene.target), "grasp_point_part_m": grasp_point_part(scene.vertices).tolist(),
        "label_fields": _LABEL_FIELDS})
    say(f"{cfg.n_samples} pose samples in {out}")
    return out


def _new_scene(workcell: Workcell, cfg: PoseCaptureConfig) -> PoseScene:
    """A fresh bin of ``1 + cfg.neighbours[1]`` parts (drawn from ``cfg.seed``; every part is placed or
    removed before a shot): the first part is the target, the others its neighbours."""
    stager: Stager = workcell.stager
    stager.new_bin(cfg.seed, 1 + cfg.neighbours[1])
    states = sorted(workcell.labels.part_states(), key=lambda s: s.id)
    kinds = sorted({s.name for s in states})
    if len(kinds) != 1:
        raise ConfigError(f"the pose captures need scenes of one part type (the part and neighbours of its kind), "
                          f"but the cell's hold {kinds or 'no parts'}: configure the cell's parts as that one part")
    ids = tuple(s.id for s in states)
    return PoseScene(ids[0], ids[1:], np.asarray(workcell.labels.part_vertices(ids[0]), np.float64),
                     workcell.cell.describe().bin)


def _part_name(labels: LabelSource, part_id: int) -> str:
    return next(s.name for s in labels.part_states() if s.id == part_id)


def _capture_pose_sample(out: Path, i: int, workcell: Workcell, scene: PoseScene, cfg: PoseCaptureConfig,
                         placement: Placement, v: int, detector: object | None) -> None:
    """Draw views of ``placement`` until one is usable, shoot it and write sample ``i`` (label last)."""
    cell, stager = workcell.cell, workcell.stager
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, POSE_STREAM, placement.index, 1000 + v]))
    intr, T_tool_camera = tool_camera(cell, CAMERA)
    T_part = placement.T_base_part
    grasp = grasp_point_part(scene.vertices)
    grasp_base = transform_points(T_part, grasp[None])[0]
    normal_base = T_part[:3, 2]
    wall_top = scene.bin.floor_z_m + scene.bin.rim_z_m  # the clearance's reference: the rim plus the floor's thickness
    for _attempt in range(cfg.max_attempts):
        tilt = float(np.arccos(rng.uniform(np.cos(np.radians(cfg.max_tilt_deg)), 1.0)))
        R = view_rotation(normal_base, tilt, rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi))
        margin = (1.0 - cfg.image_region) / 2.0
        uv = np.array([rng.uniform(margin, 1 - margin) * intr.width, rng.uniform(margin, 1 - margin) * intr.height])
        depth = float(rng.uniform(*cfg.distance_m))
        T_cam = camera_pose_for_pixel(R, grasp_base, uv, depth, intr)
        if T_cam[2, 3] < wall_top + cfg.min_camera_clearance_m:
            continue
        if not pose_camera(stager, T_cam, T_tool_camera):
            continue
        view = check_view(cell, stager, workcell.labels, CAMERA, scene.target, scene.vertices, T_part,
                          T_tool_camera, cfg.min_visible_fraction, cfg.edge_margin_px)
        if view is None:
            continue
        box = square_box(view.mask_box, cfg.box_scale)
        stager.reseed_noise(int(np.random.SeedSequence([cfg.seed, POSE_STREAM, i]).generate_state(1)[0]))
        frame = cell.capture(CAMERA)
        if detector is not None:
            box = hog_box(detector, frame.rgb, box)
            if box is None:
                continue
        elif cfg.box_jitter_scale > 0 or cfg.box_jitter_shift > 0:
            box = jitter_box(box, rng, cfg.box_jitter_scale, cfg.box_jitter_shift)
        patch, box = crop_box_patch(frame.rgb, box, cfg.patch_px)
        break
    else:
        raise CellError(f"no usable view of placement {placement.index} in {cfg.max_attempts} draws: widen "
                        "distance_m or max_tilt_deg, or lower min_visible_fraction")
    _write_sample(out, i, cfg, frame, patch, box, view, placement, v, grasp)


def _write_sample(out: Path, i: int, cfg: PoseCaptureConfig, frame: Frame, patch: np.ndarray, box: np.ndarray,
                  view: PartView, placement: Placement, v: int, grasp: np.ndarray) -> None:
    """The patch (and the frame), then the label line (the resume marker)."""
    T_bc = np.asarray(frame.T_base_camera, np.float64)
    T_part = placement.T_base_part
    p_cam = transform_points(part_in_camera(T_bc, T_part), grasp[None])[0]
    normal = part_normal_in_camera(T_bc, T_part)
    coeff = position_coefficients(p_cam, frame.intrinsics, box)
    stem = f"{i:06d}"
    write_png_atomic(out / "images" / f"{stem}.png", patch)
    if cfg.save_frames:
        write_png_atomic(out / "frames" / f"{stem}.png", frame.rgb)
    label = {
        "file": f"images/{stem}.png", "normal": rounded(normal), "position": rounded(coeff), "box_px": rounded(box),
        "mask_box_px": rounded(view.mask_box), "p_camera_m": rounded(p_cam), "T_base_camera": rounded(T_bc),
        "T_base_part": rounded(T_part), "intrinsics": intrinsics_dict(frame.intrinsics),
        "grasp_point_part_m": rounded(grasp), "depth_m": round(float(p_cam[2]), 9),
        "view_tilt_deg": round(float(np.degrees(np.arccos(np.clip(-normal[2], -1, 1)))), 6),
        "incline_deg": round(placement.incline_deg, 6), "light": placement.light, "placement": placement.index,
        "view": v, "visible_px": view.visible_px, "box_source": cfg.box_source,
        **({"frame": f"frames/{stem}.png"} if cfg.save_frames else {}),
    }
    write_bytes_atomic(out / "labels" / f"{stem}.json", label_line(label))
