"""What a cell says about itself: its cameras' models, its tool and where its bin and tray are.

A recipe needs these to plan (the bin's inside to crop and clamp to, a camera's
intrinsics and pose to back-project), and onboarding keys its caches on them:
models trained for one camera, tool and bin are not reused for another. Every
:class:`~binpick.cell.interface.Cell` answers :meth:`~binpick.cell.interface.Cell.describe`
with one :class:`CellDescription`; nothing in it is simulator-specific.

Frames and units: base frame, metres; camera frames OpenCV (x right, y down, z forward).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from binpick.errors import UnknownNameError
from binpick.geometry.camera import CameraIntrinsics

__all__ = ["BinRegion", "CameraModel", "ToolDescription", "CellDescription", "description_to_dict",
           "description_from_dict"]


@dataclass(frozen=True)
class BinRegion:
    """The inside of an open box (the bin, or the tray parts are put in), base frame, metres.

    Attributes:
        center_xy_m: the inside's centre.
        inner_size_m: its inside ``(x, y)`` extent.
        floor_z_m: the height of its floor's top face.
        rim_z_m: the height of its walls' top edge.
    """

    center_xy_m: tuple[float, float]
    inner_size_m: tuple[float, float]
    floor_z_m: float
    rim_z_m: float

    @property
    def lo_xy_m(self) -> np.ndarray:
        """``(2,)`` the inside's lower xy corner."""
        return np.asarray(self.center_xy_m, float) - np.asarray(self.inner_size_m, float) / 2

    @property
    def hi_xy_m(self) -> np.ndarray:
        """``(2,)`` the inside's upper xy corner."""
        return np.asarray(self.center_xy_m, float) + np.asarray(self.inner_size_m, float) / 2

    def contains_xy(self, points_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """``(N, 2|3)`` points → ``(N,)`` bool: over the inside, shrunk by ``margin_m`` (grown if negative)."""
        p = np.atleast_2d(np.asarray(points_m, float))[:, :2]
        return np.all((p >= self.lo_xy_m + margin_m) & (p <= self.hi_xy_m - margin_m), axis=1)

    def floor_corners_m(self) -> np.ndarray:
        """``(4, 3)`` corners of the inside's floor."""
        lo, hi = self.lo_xy_m, self.hi_xy_m
        return np.array([[lo[0], lo[1], self.floor_z_m], [hi[0], lo[1], self.floor_z_m],
                         [hi[0], hi[1], self.floor_z_m], [lo[0], hi[1], self.floor_z_m]])


@dataclass(frozen=True, eq=False)
class CameraModel:
    """One camera as the cell models it.

    Attributes:
        name: the name ``Cell.capture`` takes.
        intrinsics: of its colour image (lens distortion included).
        mount: ``"fixed"`` (on a stand: ``T_mount_camera`` is ``T_base_camera``) or ``"tool"`` (on the
            tool: ``T_mount_camera`` is ``T_tool_camera``, the hand-eye transform).
        T_mount_camera: ``(4, 4)`` the camera's pose in its mount's frame.
        has_depth: the camera delivers ``Frame.depth_m``.
        depth_intrinsics: a separate depth sensor's pinhole (its own pixels), None when depth is
            registered to the colour pixels or there is no depth.
    """

    name: str
    intrinsics: CameraIntrinsics
    mount: Literal["fixed", "tool"]
    T_mount_camera: np.ndarray
    has_depth: bool = False
    depth_intrinsics: CameraIntrinsics | None = None

    def identity(self) -> dict[str, object]:
        """Plain data that changes when anything a trained model depends on changes (rounded to 0.01 px
        and 0.01 mm, so that a recalibration within its own noise keeps the key)."""
        def intr(i: CameraIntrinsics | None):
            if i is None:
                return None
            return {"size": [i.width, i.height], "f": [round(i.fx, 2), round(i.fy, 2)],
                    "c": [round(i.cx, 2), round(i.cy, 2)], "dist": [round(float(d), 5) for d in i.dist]}
        return {"name": self.name, "intrinsics": intr(self.intrinsics), "mount": self.mount,
                "T_mount_camera": (np.round(np.asarray(self.T_mount_camera, float), 5) + 0.0).tolist(),  # no -0.0
                "has_depth": self.has_depth, "depth_intrinsics": intr(self.depth_intrinsics)}


@dataclass(frozen=True)
class ToolDescription:
    """The tool on the flange: ``kind`` (``"suction"`` or ``"jaw"``) and the sizes that shape it (metres,
    newtons; e.g. ``cup_radius_m``, ``jaw_max_opening_m``)."""

    kind: Literal["suction", "jaw"]
    params: Mapping[str, float] = field(default_factory=dict)

    def identity(self) -> dict[str, object]:
        return {"kind": self.kind, **{k: self.params[k] for k in sorted(self.params)}}


@dataclass(frozen=True, eq=False)
class CellDescription:
    """Everything a recipe and its cache key need to know about a cell.

    Attributes:
        cameras: the camera models, in ``Cell.camera_names`` order.
        tool: the tool.
        bin: where the parts lie.
        tray: where picked parts go.
    """

    cameras: tuple[CameraModel, ...]
    tool: ToolDescription
    bin: BinRegion
    tray: BinRegion

    def camera(self, name: str) -> CameraModel:
        """The model of camera ``name``; UnknownNameError lists the cell's cameras."""
        for c in self.cameras:
            if c.name == name:
                return c
        raise UnknownNameError("camera", name, [c.name for c in self.cameras])

    def identity(self) -> dict[str, object]:
        """Plain, JSON-able data for cache keys: the cameras, the tool, the bin and the tray."""
        return {"cameras": [c.identity() for c in self.cameras], "tool": self.tool.identity(),
                "bin": dataclasses.asdict(self.bin), "tray": dataclasses.asdict(self.tray)}


def _intr_dict(i: CameraIntrinsics | None) -> dict[str, object] | None:
    return None if i is None else dataclasses.asdict(i) | {"dist": [float(d) for d in i.dist]}


def _intr(d: Mapping[str, object] | None) -> CameraIntrinsics | None:
    return None if d is None else CameraIntrinsics(**{**d, "dist": tuple(d["dist"])})  # type: ignore[arg-type]


def description_to_dict(desc: CellDescription) -> dict[str, object]:
    """The exact, JSON-able form of a description (:func:`description_from_dict` reads it back)."""
    return {"cameras": [{"name": c.name, "intrinsics": _intr_dict(c.intrinsics), "mount": c.mount,
                         "T_mount_camera": np.asarray(c.T_mount_camera, float).tolist(), "has_depth": c.has_depth,
                         "depth_intrinsics": _intr_dict(c.depth_intrinsics)} for c in desc.cameras],
            "tool": {"kind": desc.tool.kind, "params": {k: float(v) for k, v in desc.tool.params.items()}},
            "bin": dataclasses.asdict(desc.bin), "tray": dataclasses.asdict(desc.tray)}


def description_from_dict(data: Mapping[str, object]) -> CellDescription:
    """A description from :func:`description_to_dict`'s form; KeyError/TypeError/ValueError when malformed."""
    def region(d):
        return BinRegion(tuple(d["center_xy_m"]), tuple(d["inner_size_m"]), float(d["floor_z_m"]), float(d["rim_z_m"]))

    cams = tuple(CameraModel(c["name"], _intr(c["intrinsics"]), c["mount"], np.asarray(c["T_mount_camera"], float),
                             bool(c["has_depth"]), _intr(c.get("depth_intrinsics")))  # type: ignore[arg-type]
                 for c in data["cameras"])  # type: ignore[union-attr]
    tool = data["tool"]
    return CellDescription(cams, ToolDescription(tool["kind"], dict(tool.get("params", {}))),  # type: ignore[index]
                           region(data["bin"]), region(data["tray"]))
