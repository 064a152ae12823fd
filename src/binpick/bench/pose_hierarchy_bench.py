"""``binpick bench pose-hierarchy``: seed 001's experiments (§6.3, chapter 7) reproduced in the cell.

* Grasping success with horizontal parts (thesis: 98 % of 96 trials) and with
  parts inclined randomly up to 29° (93 % of 150 trials), each over staged bins
  (:func:`stage_bin`): horizontal bins hold every part flat on the floor at its
  own spot; random bins lay a first layer flat and lean the rest on it (about
  30°: the least a prism can lean on one of its kind) or lay them on top — the
  thesis's "random (and possibly occluded) parts". The success rate of random
  bins counts the attempts at parts that lie within 29° (+ ``tilt_tolerance_deg``)
  when selected; attempts at parts the physics tipped further are reported apart.
* The selection phase's success (thesis: 94 %): the share of selections whose part
  had no other part lying on it (:func:`covered_by_others`, ground truth at
  selection time), in the random bins. The share of failed attempts whose part
  was covered when selected is ``occlusion_miss_rate`` (the thesis: missed
  occlusions caused about 6 %).
* Eq (7.1)'s whole-system estimate from the measured rates
  (:func:`expected_performance`).
* Normal and position errors of the CNNs on a held-out pose capture (another
  seed), against the grip tolerance (±7°, ±6 mm); the detector's precision and
  recall on held-out scenes (from onboarding); the occlusion CNN's validation accuracy.
* Per CNN: batch-1 inference milliseconds and the resident memory its loaded
  session adds; the HOG detector's milliseconds per 640×480 frame and per
  778×583 image (the thesis's size); training seconds per model.

``perception="truth"`` runs the picks on the ground truth instead of the models
(:class:`TruthPerception`): an upper bound that separates the controller's
failures from perception's.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from binpick.bench.recipe_picks import bench_picks
from binpick.bench.timing import median_ms
from binpick.cell.interface import Frame
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig
from binpick.errors import ConfigError
from binpick.geometry.transforms import (
    invert_T,
    make_T,
    rotation_about_axis,
    transform_points,
)
from binpick.perception.pose_estimate import PoseEstimate, square_box
from binpick.recipes.onboarding import cache_root
from binpick.recipes.pose_hierarchy import (
    CNN_KINDS,
    PoseHierarchyModels,
    PoseHierarchyRecipeConfig,
    nearest_part,
    onboard_pose_hierarchy,
    run_pose_hierarchy,
    top_face_centres,
)
from binpick.synth.pose_captures import CAMERA, DEFAULT_PART, mask_box, resting_pose
from binpick.synth.scan_captures import occlusion_label

__all__ = [
    "PAPER", "PoseHierarchyBenchConfig", "run_pose_hierarchy_bench", "expected_performance", "scenario_rates",
    "headline", "leaning_pose", "stage_bin", "covered_by_others", "surface_samples", "TruthPerception",
    "scenario_picks", "model_timings", "session_memory_mb", "hog_timings", "rss_mb",
]

Say = Callable[[str], None]

PAPER = {
    "success_horizontal": 0.98, "trials_horizontal": 96, "success_random": 0.93, "trials_random": 150,
    "selection_success": 0.94, "expected_performance": 0.948, "horizontal_share": 0.7,
    "occlusion_miss_rate": 0.06, "occlusion_trials": 100, "aligning_iterations": 5,
    "ms": {"normal": 53.0, "position": 55.0, "occlusion": 43.0}, "memory_mb": {"normal": 166, "position": 87,
                                                                                "occlusion": 172},
    "hog_ms": 809.0, "hog_image": "778×583", "train_hours_per_model": 14.0, "pose_samples": 1726,
    "grip_tolerance": {"deg": 7.0, "mm": 6.0}, "machine": "4-core Intel i5 @ 1.6 GHz laptop, no GPU",
}
"""The thesis's numbers (§3, §6.3, chapter 7)."""


@dataclass(frozen=True)
class PoseHierarchyBenchConfig:
    """What the bench measures and how much.

    Attributes:
        part: the one part (thesis: a rotationally symmetric bracket).
        episodes, parts_per_bin: bins per scenario and parts in each (12 × 10: ≥ 100 attempts each).
        stacked_share: share of a random bin's parts laid on the first layer (:func:`stage_bin`).
        lean_deg: the range their lean is drawn from (they settle within a degree or two of it).
        max_incline_deg, tilt_tolerance_deg: the thesis's largest tilt (29°), and the slack a part may
            lie beyond it and still count as within it (the prism leans at 27.5° at the least).
        horizontal_share: eq (7.1)'s P_ph, the share of horizontal unoccluded parts (thesis: 0.7).
        heldout_pose_samples, heldout_seed: the held-out pose capture for the normal/position errors.
        timing_repeats, hog_repeats: timed runs per CNN and per HOG image size (medians).
        perception: ``"models"`` (the recipe) or ``"truth"`` (:class:`TruthPerception`, an upper bound).
        lights: picking bins draw their light from these.
        seed: the picking bins' seeds derive from it.
        recipe: the recipe's configuration (onboarding included).
    """

    part: str = DEFAULT_PART
    episodes: int = 12
    parts_per_bin: int = 10
    stacked_share: float = 0.4
    lean_deg: tuple[float, float] = (28.0, 32.0)
    max_incline_deg: float = 29.0
    tilt_tolerance_deg: float = 4.0
    horizontal_share: float = 0.7
    heldout_pose_samples: int = 300
    heldout_seed: int = 1
    timing_repeats: int = 200
    hog_repeats: int = 10
    perception: Literal["models", "truth"] = "models"
    lights: tuple[str, ...] = ("strong", "mixed", "weak")
    seed: int = 3000
    recipe: PoseHierarchyRecipeConfig = field(default_factory=PoseHierarchyRecipeConfig)

    def __post_init__(self) -> None:
        if self.episodes < 1 or not 1 <= self.parts_per_bin <= 20:
            raise ConfigError(f"episodes must be >= 1 and parts_per_bin in 1..20 (flat slots in the bin), got "
                              f"{self.episodes}, {self.parts_per_bin}")
        if not 0.0 <= self.stacked_share < 1.0 or not 0.0 <= self.horizontal_share <= 1.0:
            raise ConfigError("stacked_share must be in [0, 1) and horizontal_share in [0, 1]")

    @classmethod
    def quick(cls) -> PoseHierarchyBenchConfig:
        """Small captures, short training and a few bins: within 15 minutes on the 2-core CPU."""
        from binpick.recipes.pose_hierarchy import PoseHierarchyOnboardingConfig
        from binpick.synth.pose_captures import PoseCaptureConfig
        from binpick.synth.scan_captures import (
            DetectorCaptureConfig,
            OcclusionCaptureConfig,
        )
        from binpick.training.config import default_train_config

        onb = PoseHierarchyOnboardingConfig(
            detector_capture=DetectorCaptureConfig(n_scenes=8), detector_test_scenes=2,
            pose_capture=PoseCaptureConfig(n_samples=600), occlusion_capture=OcclusionCaptureConfig(n_scenes=12),
            normal=default_train_config("normal", epochs=25), position=default_train_config("position", epochs=25),
            occlusion=default_train_config("occlusion", epochs=10))
        return cls(episodes=2, parts_per_bin=5, heldout_pose_samples=60, timing_repeats=50, hog_repeats=3,
                   recipe=PoseHierarchyRecipeConfig(onboarding=onb, max_attempts=12))


# ----------------------------------------------------------------------------- eq 7.1 and the rates


def expected_performance(success_horizontal: float | None, success_random: float | None,
                         selection_success: float | None, horizontal_share: float = 0.7) -> float | None:
    """Eq (7.1): ``R = P_ph · P_sh + P_so · P_pr · P_sr`` with ``P_pr = 1 − P_ph``.

    Args:
        success_horizontal: P_sh, grasping success with horizontal parts.
        success_random: P_sr, grasping success with randomly inclined parts.
        selection_success: P_so, the selection phase's success (1 assumed for the horizontal
            unoccluded parts).
        horizontal_share: P_ph (thesis: 0.7).

    Returns:
        R in [0, 1]; None when a rate is unknown.
    """
    if None in (success_horizontal, success_random, selection_success):
        return None
    if not 0.0 <= horizontal_share <= 1.0:
        raise ValueError(f"horizontal_share must be a share in [0, 1], got {horizontal_share}")
    return horizontal_share * success_horizontal + selection_success * (1.0 - horizontal_share) * success_random


def _in_scope(tilt_deg: float, max_deg: float) -> bool:
    """Within ``max_deg`` of upright or of upside down (the default part is the same either way up)."""
    return min(tilt_deg, 180.0 - tilt_deg) <= max_deg


def _mean(values: list) -> float | None:
    return float(np.mean(values)) if values else None


def scenario_rates(records: list[dict[str, Any]], max_tilt_deg: float) -> dict[str, Any]:
    """Rates of one scenario's attempt records (``AttemptRecord`` dicts, optionally with
    ``occluded_at_selection``).

    Returns:
        ``attempts``; ``in_scope_attempts`` and ``success_rate`` over attempts at parts tilted at most
        ``max_tilt_deg``; ``success_rate_all``; ``selection_success`` (share of selections whose part
        was not covered); ``occlusion_miss_rate`` (covered when selected, among the failed attempts);
        ``aligning_iterations_mean``; ``failure_reasons``.
    """
    scope = [r for r in records if _in_scope(float(r["tilt_deg"]), max_tilt_deg)]
    known = [r for r in records if r.get("occluded_at_selection") is not None]
    failed = [r for r in known if not r["success"]]
    reasons: dict[str, int] = {}
    for r in records:
        if not r["success"]:
            k = str(r["reason"]).split(":")[0]
            reasons[k] = reasons.get(k, 0) + 1
    return {
        "attempts": len(records), "in_scope_attempts": len(scope),
        "success_rate": _mean([bool(r["success"]) for r in scope]),
        "success_rate_all": _mean([bool(r["success"]) for r in records]),
        "selection_success": _mean([not r["occluded_at_selection"] for r in known]),
        "occlusion_miss_rate": _mean([bool(r["occluded_at_selection"]) for r in failed]),
        "aligning_iterations_mean": _mean([r["aligning_iterations"] for r in records
                                           if r.get("aligning_iterations") is not None]),
        "failure_reasons": reasons,
    }


# ----------------------------------------------------------------------------- staged bins


def _flat_slots(cell: SimCell, margin_m: float, spacing_m: float) -> np.ndarray:
    """``(K, 2)`` centres of a grid of flat-part spots inside the bin, ``margin_m`` from the walls."""
    b = cell.config.bin
    half = np.asarray(b.inner_size_m) / 2.0 - margin_m
    nx, ny = (int(np.floor(2 * h / spacing_m)) + 1 for h in half)
    xs = np.linspace(-half[0], half[0], nx) if nx > 1 else np.zeros(1)
    ys = np.linspace(-half[1], half[1], ny) if ny > 1 else np.zeros(1)
    return np.array([[x, y] for x in xs for y in ys]) + np.asarray(b.center_xy_m)


def leaning_pose(vertices: np.ndarray, T_support: np.ndarray, support_vertices: np.ndarray, out_xy: np.ndarray,
                 incline_rad: float, yaw_rad: float = 0.0) -> np.ndarray | None:
    """``(4, 4)`` pose of a part leaning on a flat support: its bottom face on the support's top edge
    in direction ``out_xy`` (unit, base xy), its lowest point on the support's floor, inclined by
    ``incline_rad`` away from the support (its normal tilted towards ``out_xy``); None when the edge
    would lie beyond the part's bottom face (too flat a lean for the support's height).

    Args:
        vertices, support_vertices: ``(N, 3)`` meshes in their part frames (z up, bottom face at min z).
        T_support: ``(4, 4)`` the support's pose, lying flat on the floor.
        yaw_rad: the leaning part's turn about its own axis.
    """
    out = np.r_[np.asarray(out_xy, float) / np.linalg.norm(out_xy), 0.0]
    z = np.array([0.0, 0.0, 1.0])
    R = rotation_about_axis(np.cross(z, out), incline_rad) @ rotation_about_axis(z, yaw_rad)
    n = R[:, 2]
    sup = transform_points(T_support, support_vertices)
    floor = float(sup[:, 2].min())
    # The tilted bottom face first touches the support's highest vertex furthest towards ``out``; only its
    # height and its reach along ``out`` enter the plane's equation, so take the point on the centre's ray.
    reach = float(((sup[:, :2] - T_support[:2, 3]) @ out[:2]).max())
    edge = np.r_[T_support[:2, 3] + reach * out[:2], float(sup[:, 2].max())]
    V = np.asarray(vertices, float) @ R.T
    c_z = floor - float(V[:, 2].min())
    bottom = float(np.asarray(vertices)[:, 2].min())  # the bottom face: n · (p − c) = bottom
    # the support's edge lies on the bottom face's plane: solve for the centre's offset along out
    c_u = float(edge[:2] @ out[:2]) - (bottom - n[2] * (edge[2] - c_z)) / float(n[:2] @ out[:2])
    lateral = edge[:2] - float(edge[:2] @ out[:2]) * out[:2]
    c = np.r_[lateral + c_u * out[:2], c_z]
    face_centre = c + bottom * n
    inner = float(np.linalg.norm(np.asarray(vertices)[:, :2], axis=1).min())
    if np.linalg.norm(edge - face_centre) >= inner:
        return None
    return make_T(R, c)


def stage_bin(cell: SimCell, rng: np.random.Generator, stacked_share: float,
              lean_deg: tuple[float, float] = (28.0, 32.0), settle_s: float = 1.5) -> None:
    """Re-lay the bin's parts (the thesis's test bins) and let them settle.

    ``1 − stacked_share`` of them lie flat on the floor at their own grid spots (random yaw, a few mm of
    jitter); each of the rest leans on a random one of those (:func:`leaning_pose`, inclined by a drawn
    angle in ``lean_deg``, towards a free side), or, where no side is free, lies flat on top of it.

    A rigid part rests inclined only on something: leaning on a neighbour of its own height, the
    40 × 80 mm octagonal prism cannot lie flatter than asin(40 / 86.6) ≈ 27.5°, so random bins hold
    flat parts (on the floor or on others) and parts leaning at about 28–32°, not the whole 0–29° range.

    Raises:
        ConfigError: more flat parts than the bin has spots for.
    """
    from binpick.cell.sim.staging import pose_part

    ids = cell.parts_in_bin()
    if not ids:
        return
    floor = cell.config.bin.floor_thickness_m
    verts = {pid: cell.part_types[cell.part_kind[pid]].visual_vertices for pid in ids}
    radius = max(float(np.linalg.norm(v[:, :2], axis=1).max()) for v in verts.values())
    n_flat = max(len(ids) - round(stacked_share * len(ids)), 1)
    slots = _flat_slots(cell, radius + 0.01, 2 * radius + 0.012)
    if n_flat > len(slots):
        raise ConfigError(f"{n_flat} flat parts do not fit the bin's {len(slots)} spots: use fewer parts per bin")
    z = np.array([0.0, 0.0, 1.0])
    flat: dict[int, np.ndarray] = {}
    for pid, xy in zip(ids[:n_flat], slots[rng.choice(len(slots), n_flat, replace=False)]):
        flat[pid] = resting_pose(verts[pid], rotation_about_axis(z, rng.uniform(-np.pi, np.pi)),
                                 xy + rng.uniform(-0.004, 0.004, 2), floor)
        pose_part(cell, pid, flat[pid])
    b = cell.config.bin
    half = np.asarray(b.inner_size_m) / 2.0 - radius
    taken = [T[:2, 3] for T in flat.values()]
    for k, pid in enumerate(ids[n_flat:]):
        sid = ids[int(rng.integers(n_flat))]
        T = None
        for a in rng.permutation(8) * (np.pi / 4) + rng.uniform(0, np.pi / 4):
            T = leaning_pose(verts[pid], flat[sid], verts[sid], np.array([np.cos(a), np.sin(a)]),
                             np.radians(rng.uniform(*lean_deg)), rng.uniform(-np.pi, np.pi))
            ok = T is not None and np.all(np.abs(T[:2, 3] - b.center_xy_m) <= half) and all(
                np.linalg.norm(T[:2, 3] - q) > 1.6 * radius for q in taken if not np.allclose(q, flat[sid][:2, 3]))
            if ok:
                break
            T = None
        if T is None:  # no free side: flat on top of the support
            T = resting_pose(verts[pid], rotation_about_axis(z, rng.uniform(-np.pi, np.pi)), flat[sid][:2, 3],
                             floor + float(np.ptp(verts[sid][:, 2])) + 0.002 + 0.045 * k)
        taken.append(T[:2, 3])
        pose_part(cell, pid, T)
    cell.wait(settle_s)


def _top_faces(cell: SimCell) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    """Per part in the bin: top-face centre (world), its normal, and the part's radius (metres)."""
    poses = {p.id: p.T_world_part for p in cell.part_states()}
    return {pid: (c, poses[pid][:3, 2].copy(),
                  float(np.linalg.norm(cell.part_types[cell.part_kind[pid]].visual_vertices[:, :2], axis=1).max()))
            for pid, c in top_face_centres(cell).items()}


def surface_samples(vertices: np.ndarray, faces: np.ndarray, steps: int = 6) -> np.ndarray:
    """``(M, 3)`` points on a triangle mesh: each face sampled on a barycentric grid of ``steps`` intervals
    (vertices, edges and inside), in the mesh's frame."""
    ij = [(i, j) for i in range(steps + 1) for j in range(steps + 1 - i)]
    w = np.array([(i, j, steps - i - j) for i, j in ij], float) / steps  # (K, 3) barycentric weights
    tri = np.asarray(vertices, float)[np.asarray(faces, int)]  # (F, 3, 3)
    return np.einsum("kc,fcd->fkd", w, tri).reshape(-1, 3)


def covered_by_others(cell: SimCell, part_id: int, clearance_m: float = 0.005) -> bool:
    """Whether another part lies on ``part_id``: a point of its surface (:func:`surface_samples`) is more
    than ``clearance_m`` above the part's top face, inside the part's footprint (ground truth)."""
    faces = _top_faces(cell)
    if part_id not in faces:
        return False
    c, n, r = faces[part_id]
    poses = {p.id: p.T_world_part for p in cell.part_states()}
    for other in faces:
        if other == part_id:
            continue
        g = cell.part_types[cell.part_kind[other]]
        d = transform_points(poses[other], surface_samples(g.visual_vertices, g.visual_faces)) - c
        up = d @ n
        lateral = np.linalg.norm(d - up[:, None] * n, axis=1)
        if np.any((up > clearance_m) & (lateral < r)):
            return True
    return False


# ----------------------------------------------------------------------------- ground-truth perception


class TruthPerception:
    """The controller's detect / estimate / occlusion from the cell's ground truth (an upper bound).

    Detections: square boxes (× 1.1, as the captures) of the parts at least ``min_visible`` visible in the
    frame's camera; poses: their true top-face centres and normals; occlusion: the cell's occlusion
    relations (:func:`binpick.synth.scan_captures.occlusion_label`). Valid for the frame last captured
    (nothing moves between a capture and the questions about it).
    """

    def __init__(self, cell: SimCell, min_visible: float = 0.6, camera: str = CAMERA) -> None:
        self.cell, self.min_visible, self.camera = cell, min_visible, camera
        self._key: int | None = None
        self._scene: tuple[dict, dict[int, np.ndarray]] = ({}, {})

    def scene(self, frame: Frame) -> tuple[dict, dict[int, np.ndarray]]:
        """``(visibility per part, box per detected part)`` of the frame's scene."""
        if self._key != id(frame.rgb):
            vis, ids = self.cell.visibility(self.camera)
            boxes = {}
            for pid, v in sorted(vis.items()):
                box = mask_box(ids == pid)
                if v.unoccluded_px and v.visible_fraction >= self.min_visible and box is not None:
                    boxes[pid] = square_box(box, 1.1)
            self._key, self._scene = id(frame.rgb), (vis, boxes)
        return self._scene

    def part_of(self, frame: Frame, box: np.ndarray) -> int:
        """The detected part whose box is nearest ``box``."""
        _, boxes = self.scene(frame)
        return min(boxes, key=lambda p: float(np.linalg.norm(boxes[p][:2] - np.asarray(box)[:2])))

    def detect(self, frame: Frame) -> np.ndarray:
        return np.array(list(self.scene(frame)[1].values())).reshape(-1, 4)

    def pose(self, frame: Frame, box: np.ndarray, part_id: int) -> PoseEstimate:
        """The true pose of ``part_id`` as an estimate for ``box`` (coefficients left zero)."""
        c, n, _ = _top_faces(self.cell)[part_id]
        R = frame.T_base_camera[:3, :3]
        return PoseEstimate(np.asarray(box, float), np.zeros(3), R.T @ n,
                            transform_points(invert_T(frame.T_base_camera), c[None])[0], n, c)

    def estimate(self, frame: Frame, boxes: np.ndarray) -> list[PoseEstimate]:
        return [self.pose(frame, b, self.part_of(frame, b)) for b in np.asarray(boxes).reshape(-1, 4)]

    def occlusion(self, frame: Frame, box_a: np.ndarray, box_b: np.ndarray) -> str:
        vis, _ = self.scene(frame)
        label = occlusion_label(self.part_of(frame, box_a), self.part_of(frame, box_b),
                                {pid: v.occluded_by for pid, v in vis.items()})
        return label or "same"

    def callables(self) -> dict[str, Callable]:
        """``detect``, ``estimate``, ``occlusion`` keyword arguments of :func:`run_pose_hierarchy`."""
        return {"detect": self.detect, "estimate": self.estimate, "occlusion": self.occlusion}


# ----------------------------------------------------------------------------- picks


def scenario_picks(cfg: PoseHierarchyBenchConfig, models: PoseHierarchyModels | None, scenario: str,
                   stacked_share: float, seed: int) -> dict[str, Any]:
    """One scenario's picking episodes (:func:`bench_picks`) on staged bins; its records carry
    ``occluded_at_selection`` (:func:`covered_by_others` when the part was selected), and the result
    the rates of :func:`scenario_rates`. ``models`` may be None with ``cfg.perception == "truth"``."""
    flags: dict[tuple[int, int], bool] = {}

    def policy(cell: SimCell, on_attempt: Callable) -> Any:
        stage_bin(cell, np.random.default_rng([cfg.seed, cell.seed]), stacked_share, cfg.lean_deg)
        last: dict[str, bool] = {}

        def on_select(sel) -> None:
            pid = nearest_part(top_face_centres(cell), sel.estimate.p_base_m)
            last["covered"] = pid is not None and covered_by_others(cell, pid)

        def seen(rec) -> None:
            flags[(cell.seed, rec.attempt)] = last.pop("covered", False)
            on_attempt(rec)

        eyes = TruthPerception(cell).callables() if cfg.perception == "truth" else {}
        return run_pose_hierarchy(cell, cell, models, cfg.recipe, seen, on_select=on_select, **eyes)

    picks = bench_picks((cfg.part,), cfg.parts_per_bin, cfg.episodes, seed, policy, cfg.lights)
    records = [dict(r, occluded_at_selection=flags.get((r["seed"], r["attempt"]))) for r in picks["records"]]
    rates = scenario_rates(records, cfg.max_incline_deg + cfg.tilt_tolerance_deg if stacked_share else
                           cfg.tilt_tolerance_deg)
    return {"scenario": scenario, **{k: v for k, v in picks.items() if k != "records"}, "rates": rates,
            "records": records}


# ----------------------------------------------------------------------------- timings


def rss_mb() -> float:
    """Resident memory of this process, MB (Linux ``/proc/self/status``; NaN elsewhere)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


_MEMORY_PROBE = """
import sys
from pathlib import Path
import numpy as np
from binpick.bench.pose_hierarchy_bench import rss_mb
from binpick.models.predictor import Predictor
base = rss_mb()
pred = Predictor.load(Path(sys.argv[1]), threads=int(sys.argv[2]))
pred(np.zeros((1, *(pred.input_shape or (3, 64, 64))), np.float32))
print(rss_mb() - base)
"""


def session_memory_mb(model_dir: Path, threads: int = 1) -> float:
    """Resident memory (MB) that loading one model and one batch-1 call add to a fresh Python process
    (everything imported first), as the thesis's "memory used for loading the models"; NaN on failure."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(model_dir), str(threads)], capture_output=True,
                       text=True, timeout=300, check=False)
    try:
        return float(r.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return float("nan")


def model_timings(model_dirs: dict[str, Path], repeats: int, threads: int = 1,
                  memory: bool = True) -> dict[str, dict[str, float]]:
    """Per model folder: ``ms`` (median batch-1 ONNX Runtime call on a random input of its shape) and,
    with ``memory``, ``memory_mb`` (:func:`session_memory_mb`; a few seconds per model)."""
    from binpick.models.predictor import Predictor

    out = {}
    for name, d in model_dirs.items():
        pred = Predictor.load(Path(d), threads=threads)
        x = np.random.default_rng(0).random((1, *(pred.input_shape or (3, 64, 64))), dtype=np.float32)
        out[name] = {"ms": median_ms(lambda p=pred, x=x: p(x), repeats, warmup=3)}
        if memory:
            out[name]["memory_mb"] = session_memory_mb(Path(d), threads)
    return out


def hog_timings(detector_path: Path, frame: np.ndarray, repeats: int) -> dict[str, float]:
    """Median ms of one HOG detection on ``frame`` and on it resized to the thesis's 778×583."""
    import cv2

    from binpick.perception.hog_detector import detect, load_detector

    det = load_detector(detector_path)
    big = cv2.resize(frame, (778, 583), interpolation=cv2.INTER_LINEAR)
    return {"hog_ms": median_ms(lambda: detect(det, frame), repeats, warmup=1),
            "hog_ms_778x583": median_ms(lambda: detect(det, big), repeats, warmup=1),
            "frame": f"{frame.shape[1]}×{frame.shape[0]}"}


# ----------------------------------------------------------------------------- the bench


def run_pose_hierarchy_bench(cfg: PoseHierarchyBenchConfig, say: Say = lambda _m: None, work_dir: Path | None = None,
                             on_stage: Callable[[dict], None] | None = None) -> dict:
    """Every measurement of the module docstring; ``on_stage`` gets the partial result after the model
    scores and timings and after each scenario's picks."""
    from binpick.perception.pose_estimate import evaluate_pose_models
    from binpick.synth.pose_captures import capture_pose_dataset
    from binpick.synth.scan_captures import load_detector_samples

    t0 = time.perf_counter()
    stage = on_stage or (lambda _r: None)
    cell_cfg = SimCellConfig(parts=(cfg.part,))
    onb = cfg.recipe.onboarding
    models = onboard_pose_hierarchy(cell_cfg, onb, say)
    done = models.done
    work = Path(work_dir or cache_root() / "bench-pose-hierarchy")
    say(f"capturing {cfg.heldout_pose_samples} held-out pose samples (seed {cfg.heldout_seed})")
    held = capture_pose_dataset(work / f"heldout-{cfg.heldout_pose_samples}-seed{cfg.heldout_seed}",
                                dataclasses.replace(onb.pose_capture, n_samples=cfg.heldout_pose_samples,
                                                    seed=cfg.heldout_seed), cell_cfg, cfg.part, say)
    errors = evaluate_pose_models(models.normal, models.position, held, threads=cfg.recipe.threads, tta=cfg.recipe.tta)
    say("timing the CNNs and the HOG detector")
    timings = model_timings({k: models.model_dir(k) for k in CNN_KINDS}, cfg.timing_repeats, cfg.recipe.threads)
    frames = load_detector_samples(models.detector_data,
                                   slice(onb.detector_capture.n_scenes - onb.detector_test_scenes, None)).frames
    metrics = done["metrics"]
    res: dict[str, Any] = {
        "paper": PAPER, "config": dataclasses.asdict(cfg), "models": str(models.root),
        "pose_errors": errors, "detector": metrics["detector"],
        "occlusion_val_accuracy": metrics["occlusion"]["best"].get("val_accuracy"),
        "ms": {k: v["ms"] for k, v in timings.items()}, "memory_mb": {k: v["memory_mb"] for k, v in timings.items()},
        **hog_timings(models.detector, frames[0], cfg.hog_repeats),
        "train_seconds": done["train_seconds"],
        "training": {k: {"params": metrics[k].get("params"), "n_train": metrics[k].get("n_train"),
                         "epochs_run": metrics[k].get("epochs_run"), "best": metrics[k].get("best")}
                     for k in CNN_KINDS},
        "scenarios": {},
    }
    stage(res)
    for scenario, share, offset in (("horizontal", 0.0, 0), ("random", cfg.stacked_share, 500)):
        say(f"picking, {scenario} parts: {cfg.episodes} bins × {cfg.parts_per_bin} parts")
        res["scenarios"][scenario] = scenario_picks(cfg, models, scenario, share, cfg.seed + offset)
        stage(res)
    res.update(headline(res["scenarios"], cfg.horizontal_share))
    res["seconds"] = time.perf_counter() - t0
    return res


def headline(scenarios: dict[str, dict], horizontal_share: float) -> dict[str, float | None]:
    """The JSON fields the bars read, from the scenarios' rates: success with horizontal and with random
    parts, the selection phase's success and the failures from missed occlusions (random bins), eq (7.1);
    and the mean aligning iterations over every attempt."""
    h = scenarios.get("horizontal", {}).get("rates", {})
    r = scenarios.get("random", {}).get("rates", {})
    out = {"success_horizontal": h.get("success_rate"), "success_random": r.get("success_rate"),
           "selection_success": r.get("selection_success"), "occlusion_miss_rate": r.get("occlusion_miss_rate")}
    out["expected_performance"] = expected_performance(out["success_horizontal"], out["success_random"],
                                                       out["selection_success"], horizontal_share)
    iters = [rec["aligning_iterations"] for s in scenarios.values() for rec in s.get("records", [])
             if rec.get("aligning_iterations") is not None]
    out["aligning_iterations_mean"] = _mean(iters)
    return out
