"""Seed 001's test bins and its ground-truth perception, for the bench: parts laid flat on the floor or
leaning on each other (the thesis's random bins), which parts lie on others, and detect / estimate /
occlusion answered from the simulator's truth (an upper bound on the recipe's perception)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from binpick.bench.scorers import top_face_centres
from binpick.cell.interface import Frame
from binpick.cell.sim.cell import SimCell
from binpick.collect.occlusion_captures import occlusion_label
from binpick.collect.pose_config import CAMERA
from binpick.collect.pose_staging import resting_pose
from binpick.collect.pose_views import mask_box
from binpick.errors import ConfigError
from binpick.geometry.transforms import (
    invert_T,
    make_T,
    rotation_about_axis,
    transform_points,
)
from binpick.perception.pose_estimate import PoseEstimate, square_box

__all__ = ["leaning_pose", "stage_bin", "covered_by_others", "surface_samples", "TruthPerception"]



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
    relations (:func:`binpick.collect.occlusion_captures.occlusion_label`). Valid for the frame last captured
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
        """``detect``, ``estimate``, ``occlusion`` keyword arguments of the recipe's ``build_pipeline``."""
        return {"detect": self.detect, "estimate": self.estimate, "occlusion": self.occlusion}
