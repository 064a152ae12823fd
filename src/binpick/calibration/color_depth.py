"""Seed 003 §III-C in the cell: calibrate the colour → depth pixel map (eq 1) with a rectangle.

The paper holds a rectangle with its sides parallel to the image borders,
measures a side's length in the colour and in the depth frame ten times for the
scales ``l_x, l_y``, and takes the offsets ``b_x, b_y`` from ten corresponding
pixels (:func:`binpick.geometry.color_depth_map.fit_color_depth_map`,
``method="paper"``). Here the rectangle is the calibration board's white
backing plate, which the cell holds facing the camera in front of the bin
(:meth:`SimCell.show_board`): its outline is a colour edge (white plate over the
dark bin) and a depth step. Each measurement places it elsewhere, at another
distance, and finds its four corners in both images:

* colour: the bright plate (the brightest thing in view), its largest contour;
  sub-pixel edge crossings along the rows and columns of each side's middle;
  those points *undistorted* with the colour intrinsics, a line fitted to each
  side, the corners where the lines meet. Eq (1) is affine only between
  undistorted pixels (lens distortion bends the colour image's lines; the
  depth image is delivered undistorted), so the map's colour pixels are
  undistorted pixels (:func:`binpick.geometry.camera.undistort_pixels`), and so
  must be the pixels a user maps with it.
* depth: the pixels within a few centimetres of the plate's distance, their
  largest contour, then the same edge crossings and line fits.

The sides stay parallel to the image axes (the paper's condition; the finder
allows :data:`MAX_TILT_DEG`): the paper's ``l_x, l_y`` are length ratios along
the axes. The four corners of every measurement are the correspondences of the
fit; ``tilt_deg`` (off by default) turns the plate slightly, which locates its
sides far better in the coarse depth image. The result is saved as JSON (:func:`save_color_depth_calibration`)
for a recipe to load (:func:`load_color_depth_calibration`); ``binpick
calibrate color-depth`` makes it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

import cv2
import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.errors import CalibrationError, ConfigError
from binpick.geometry.camera import CameraIntrinsics, project_points, undistort_pixels
from binpick.geometry.color_depth_map import ColorDepthMap, fit_color_depth_map
from binpick.geometry.transforms import rotation_about_axis

__all__ = [
    "FORMAT", "ColorDepthCalibration", "RectangleView", "calibrate_color_depth", "find_rectangle_color",
    "find_rectangle_depth", "load_color_depth_calibration", "save_color_depth_calibration", "target_poses",
]

FORMAT = "binpick-color-depth-calibration/1"
#: The sides of the rectangle may turn this far from the image axes (the paper keeps them parallel).
MAX_TILT_DEG = 2.0
#: Pixels kept between the rectangle and the image border in both images (room for the edge scans).
BORDER_PX = 8
_SCAN_OUT_PX = 4  # each edge scan starts this far outside the rectangle's bounding box
_INSIDE_PX = (2, 6)  # the level inside the rectangle: the median of these pixels past the rough crossing
FLIP = np.diag([1.0, -1.0, -1.0])  # target frame → camera frame of a target facing the camera: x, −y, −z


def _fix(camera: str, path: Path | str) -> str:
    return f"make it with `binpick calibrate color-depth --camera {camera} --out {path}`"


@dataclass(frozen=True)
class RectangleView:
    """One measurement: the rectangle's corners, top-left, top-right, bottom-right, bottom-left.

    Attributes:
        uv_color_px: ``(4, 2)`` undistorted colour pixels.
        uv_depth_px: ``(4, 2)`` depth pixels.
        distance_m: the plate's distance from the camera (its planar depth).
    """

    uv_color_px: np.ndarray
    uv_depth_px: np.ndarray
    distance_m: float

    @property
    def side_scales(self) -> tuple[float, float]:
        """The paper's measurement: depth over colour length of the horizontal, and of the vertical sides."""
        def lengths(q: np.ndarray) -> tuple[float, float]:
            w = (q[1, 0] - q[0, 0] + q[2, 0] - q[3, 0]) / 2
            h = (q[3, 1] - q[0, 1] + q[2, 1] - q[1, 1]) / 2
            return w, h
        (wc, hc), (wd, hd) = lengths(self.uv_color_px), lengths(self.uv_depth_px)
        return wd / wc, hd / hc


@dataclass(frozen=True)
class ColorDepthCalibration:
    """A fitted eq (1) of one camera, what it was fitted on, and how well.

    Attributes:
        camera: the camera's name.
        cmap: the map; its colour pixels are *undistorted* with ``color_intrinsics``.
        color_intrinsics: the colour camera model used to undistort (with its distortion).
        depth_size_px: ``(width, height)`` of the depth image it maps into.
        method: ``"paper"`` or ``"lstsq"`` (:func:`fit_color_depth_map`).
        residual_rms_px, residual_max_px: distance between the mapped colour corners and the
            measured depth corners, depth pixels.
        uv_color_px, uv_depth_px: ``(N, 2)`` the correspondences (4 corners per measurement).
        side_scales: ``(M, 2)`` the paper's per-measurement ``l_x, l_y`` (side length ratios).
    """

    camera: str
    cmap: ColorDepthMap
    color_intrinsics: CameraIntrinsics
    depth_size_px: tuple[int, int]
    method: str
    residual_rms_px: float
    residual_max_px: float
    uv_color_px: np.ndarray
    uv_depth_px: np.ndarray
    side_scales: np.ndarray

    def depth_pixels(self, uv_color_px: np.ndarray) -> np.ndarray:
        """``(N, 2)`` depth pixels of ``(N, 2)`` pixels of the (distorted) colour image as it is delivered."""
        return self.cmap.apply(undistort_pixels(np.asarray(uv_color_px, float).reshape(-1, 2), self.color_intrinsics))

    def check_frame(self, frame) -> None:
        """Raise CalibrationError when ``frame`` (a :class:`binpick.cell.interface.Frame`) is not of the images
        this calibration was made for."""
        ci = self.color_intrinsics
        rgb_hw = tuple(frame.rgb.shape[:2])
        depth_hw = None if frame.depth_m is None else tuple(frame.depth_m.shape)
        if frame.camera != self.camera or rgb_hw != (ci.height, ci.width) or \
                depth_hw != (self.depth_size_px[1], self.depth_size_px[0]):
            raise CalibrationError(
                f"the colour-depth calibration is of camera {self.camera!r} with {ci.width}x{ci.height} colour and "
                f"{self.depth_size_px[0]}x{self.depth_size_px[1]} depth images, but the frame is of "
                f"{frame.camera!r} with {rgb_hw[::-1]} colour and {None if depth_hw is None else depth_hw[::-1]} "
                f"depth; calibrate again: `binpick calibrate color-depth --camera {frame.camera} --out FILE`")

    def to_dict(self) -> dict:
        m = self.cmap
        return {
            "format": FORMAT, "camera": self.camera, "method": self.method,
            "map": {"l_x": m.l_x, "l_y": m.l_y, "b_x": m.b_x, "b_y": m.b_y},
            "color_pixels": "undistorted with color_intrinsics (binpick.geometry.camera.undistort_pixels)",
            "color_intrinsics": self.color_intrinsics.to_dict(),
            "color_size_px": [self.color_intrinsics.width, self.color_intrinsics.height],
            "depth_size_px": list(self.depth_size_px),
            "residual_depth_px": {"rms": self.residual_rms_px, "max": self.residual_max_px},
            "measurements": len(self.side_scales),
            "side_scales": np.asarray(self.side_scales).tolist(),
            "correspondences": {"color_px": np.asarray(self.uv_color_px).tolist(),
                                "depth_px": np.asarray(self.uv_depth_px).tolist()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> ColorDepthCalibration:
        if d.get("format") != FORMAT:
            raise ValueError(f"format is {d.get('format')!r}, not {FORMAT!r}")
        m, r, c = d["map"], d["residual_depth_px"], d["correspondences"]
        return cls(str(d["camera"]), ColorDepthMap(m["l_x"], m["l_y"], m["b_x"], m["b_y"]),
                   CameraIntrinsics.from_dict(d["color_intrinsics"]),
                   (int(d["depth_size_px"][0]), int(d["depth_size_px"][1])), str(d["method"]),
                   float(r["rms"]), float(r["max"]), np.asarray(c["color_px"], float).reshape(-1, 2),
                   np.asarray(c["depth_px"], float).reshape(-1, 2),
                   np.asarray(d["side_scales"], float).reshape(-1, 2))


def save_color_depth_calibration(path: str | os.PathLike, cal: ColorDepthCalibration) -> Path:
    """Write ``cal`` as JSON, atomically; returns the path."""
    path = Path(path)
    write_json_atomic(path, cal.to_dict())
    return path


def load_color_depth_calibration(path: str | os.PathLike, camera: str = "overhead") -> ColorDepthCalibration:
    """Read a calibration written by :func:`save_color_depth_calibration`.

    Raises:
        CalibrationError: the file is missing or not such a calibration; the message names the
            command that makes it (``camera`` only fills in that command).
    """
    import json

    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"no colour-depth calibration at {path}; {_fix(camera, path)}")
    try:
        return ColorDepthCalibration.from_dict(json.loads(path.read_text()))
    except (ValueError, KeyError, TypeError, IndexError, ConfigError) as e:
        raise CalibrationError(f"{path} is not a colour-depth calibration ({e}); {_fix(camera, path)} again") from None


# ------------------------------------------------------------------ the rectangle in an image
def _largest_box(mask: np.ndarray, what: str) -> tuple[int, int, int, int]:
    """Inclusive ``(u0, v0, u1, v1)`` bounds of the largest blob of ``mask``, checked to be a rectangle."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise CalibrationError(f"no calibration rectangle in the {what} image")
    c = max(contours, key=cv2.contourArea)
    area = cv2.contourArea(c)
    (_, _), (rw, rh), _ = cv2.minAreaRect(c)
    if area < 400 or area < 0.9 * rw * rh:
        raise CalibrationError(f"the largest blob in the {what} image ({area:.0f} px) is not a rectangle: keep the "
                               "plate wholly in view, in front of an empty bin, and the robot out of the view")
    x, y, w, h = cv2.boundingRect(c)
    H, W = mask.shape
    if x < _SCAN_OUT_PX or y < _SCAN_OUT_PX or x + w > W - _SCAN_OUT_PX or y + h > H - _SCAN_OUT_PX:
        raise CalibrationError(f"the calibration rectangle touches the {what} image's border: it must lie wholly "
                               "inside both images")
    return x, y, x + w - 1, y + h - 1


def _first_at_or_above(p: np.ndarray, level: float) -> int | None:
    """The first index ``i >= 1`` with ``p[i] >= level``, the profile below it before; None when there is none."""
    above = np.nonzero(p >= level)[0]
    return None if len(above) == 0 or above[0] == 0 else int(above[0])


def _side_points(img: np.ndarray, box: tuple[int, int, int, int], side: str) -> np.ndarray:
    """``(N, 2)`` sub-pixel ``(u, v)`` points of one side where the rows (columns) cross it, scanned from
    outside: at the level halfway between the outside and the inside of each scan line."""
    u0, v0, u1, v1 = box
    H, W = img.shape
    # view the image so that the side is a "left" side, scanned along rows from low column to high
    if side == "left":
        view, c0, r0, r1 = img, u0, v0, v1
    elif side == "right":
        view, c0, r0, r1 = img[:, ::-1], W - 1 - u1, v0, v1
    elif side == "top":
        view, c0, r0, r1 = img.T, v0, u0, u1
    else:
        view, c0, r0, r1 = img.T[:, ::-1], H - 1 - v1, u0, u1
    k = max(3, int(0.12 * (r1 - r0)))  # keep away from the corners
    rows = np.arange(r0 + k, r1 - k + 1)
    slack = math.ceil(math.tan(math.radians(MAX_TILT_DEG)) * (r1 - r0)) + 2  # a tilted side's edge moves inwards
    start = c0 - _SCAN_OUT_PX
    prof = view[rows, start:min(c0 + slack + _INSIDE_PX[1] + 1, view.shape[1])].astype(np.float64)
    pts = []
    for r, p in zip(rows, prof, strict=True):
        lo = p[0]
        i0 = _first_at_or_above(p, (lo + p.max()) / 2)  # rough crossing; then the level inside, just past it
        if i0 is None:
            continue
        inside = p[i0 + _INSIDE_PX[0]:i0 + _INSIDE_PX[1] + 1]
        hi = float(np.median(inside if len(inside) else p[i0:]))
        lev = (lo + hi) / 2
        i = _first_at_or_above(p, lev)
        if not hi > lo or i is None:
            continue
        pts.append((r, start + i - 1 + (lev - p[i - 1]) / (p[i] - p[i - 1])))
    pts = np.asarray(pts, float).reshape(-1, 2)
    r, pos = pts[:, 0], pts[:, 1]
    if side == "left":
        return np.column_stack([pos, r])
    if side == "right":
        return np.column_stack([W - 1 - pos, r])
    if side == "top":
        return np.column_stack([r, pos])
    return np.column_stack([r, H - 1 - pos])


def _fit_side(pts: np.ndarray, vertical: bool, what: str) -> tuple[float, float]:
    """``(a, b)`` of ``u = a v + b`` (vertical side) or ``v = a u + b``, one pass of outlier rejection."""
    if len(pts) < 5:
        raise CalibrationError(f"too few edge points on a side of the {what} rectangle ({len(pts)})")
    x, y = (pts[:, 1], pts[:, 0]) if vertical else (pts[:, 0], pts[:, 1])
    a, b = np.polyfit(x, y, 1)
    res = np.abs(y - (a * x + b))
    keep = res <= max(1.0, 4.0 * float(np.median(res)))
    if keep.sum() >= 5 and not keep.all():
        a, b = np.polyfit(x[keep], y[keep], 1)
    if math.degrees(abs(math.atan(a))) > MAX_TILT_DEG:
        raise CalibrationError(f"a side of the {what} rectangle is {math.degrees(math.atan(a)):.1f}° off the image "
                               f"axes: hold the rectangle parallel to the image borders (seed 003), within "
                               f"{MAX_TILT_DEG}°")
    return float(a), float(b)


def _corners(img: np.ndarray, mask: np.ndarray, what: str, undistort: CameraIntrinsics | None) -> np.ndarray:
    box = _largest_box(mask, what)
    lines = {}
    for side in ("left", "right", "top", "bottom"):
        pts = _side_points(img, box, side)
        if undistort is not None and len(pts):
            pts = undistort_pixels(pts, undistort)
        lines[side] = _fit_side(pts, side in ("left", "right"), what)

    def meet(vert: str, horiz: str) -> tuple[float, float]:
        (a1, b1), (a2, b2) = lines[vert], lines[horiz]  # u = a1 v + b1, v = a2 u + b2
        u = (a1 * b2 + b1) / (1.0 - a1 * a2)
        return u, a2 * u + b2

    return np.array([meet("left", "top"), meet("right", "top"), meet("right", "bottom"), meet("left", "bottom")])


def find_rectangle_color(rgb: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """``(4, 2)`` undistorted colour pixels of a bright rectangle's corners (top-left, top-right,
    bottom-right, bottom-left): the brightest blob (> 75 % of the 99.5th percentile grey level), its
    sides' edge crossings undistorted with ``intrinsics`` and fitted with lines."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[:2] != (intrinsics.height, intrinsics.width):
        raise CalibrationError(f"rgb must be ({intrinsics.height}, {intrinsics.width}, 3) like the intrinsics, "
                               f"got {rgb.shape}")
    grey = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2GRAY).astype(np.float64)
    mask = grey > 0.75 * np.percentile(grey, 99.5)
    return _corners(grey, mask, "colour", intrinsics)


def find_rectangle_depth(depth_m: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """``(4, 2)`` depth pixels of the corners (top-left, top-right, bottom-right, bottom-left) of the
    rectangle whose pixels read between ``near_m`` and ``far_m``: a depth step all round."""
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2:
        raise CalibrationError(f"depth_m must be an (H, W) depth image, got shape {depth.shape}")
    mask = np.isfinite(depth) & (depth >= near_m) & (depth <= far_m)
    return _corners(mask.astype(np.float64), mask, "depth", None)


# ------------------------------------------------------------------ the measurements in the cell
class _TargetCell(Protocol):
    def capture(self, camera: str): ...
    def show_board(self, T_world_board: np.ndarray | None) -> None: ...
    @property
    def board_size_m(self) -> tuple[float, float]: ...  # read only when ``size_m`` is None


def _fits(corners_camera: np.ndarray, intr: CameraIntrinsics, distort: bool) -> bool:
    uv = project_points(corners_camera, intr, distort=distort)
    return bool(np.all(np.isfinite(uv)) and uv.min() >= BORDER_PX and np.all(uv[:, 0] <= intr.width - 1 - BORDER_PX)
                and np.all(uv[:, 1] <= intr.height - 1 - BORDER_PX))


def target_poses(T_world_camera: np.ndarray, color: CameraIntrinsics, depth: CameraIntrinsics,
                 size_m: tuple[float, float], background_m: float, n: int,
                 rng: np.random.Generator, tilt_deg: float = 0.0) -> list[tuple[np.ndarray, float]]:
    """``n`` placements ``(T_world_target, distance_m)`` of a ``size_m`` rectangle facing the camera with its
    sides along the image axes (target frame: z towards the camera, x along the image's u), wholly inside
    both images with :data:`BORDER_PX` to spare, at least 10 cm in front of the background, at distances
    spread evenly from where it just fits. ``tilt_deg`` turns each about the optical axis by that angle,
    either way (drawn)."""
    if not 0.0 <= tilt_deg <= MAX_TILT_DEG - 0.5:
        raise ConfigError(f"tilt_deg must be within 0..{MAX_TILT_DEG - 0.5}° (the sides stay near the image axes), "
                          f"got {tilt_deg}")
    T = np.asarray(T_world_camera, float)
    hw, hh = size_m[0] / 2, size_m[1] / 2
    flat = np.array([[-hw, -hh, 0.0], [hw, -hh, 0.0], [hw, hh, 0.0], [-hw, hh, 0.0]])

    def reach(K: CameraIntrinsics) -> float:  # metres of half-width per metre of distance, in the narrower axis
        return min((min(K.cx, K.width - 1 - K.cx) - BORDER_PX) / K.fx / hw,
                   (min(K.cy, K.height - 1 - K.cy) - BORDER_PX) / K.fy / hh)

    d_min = 1.08 / min(reach(color), reach(depth))
    d_max = min(1.6 * d_min, background_m - 0.1)
    if not d_max > d_min:
        raise CalibrationError(f"the {size_m[0]:.3f} x {size_m[1]:.3f} m calibration plate fits in both images only "
                               f"nearer than {d_min:.2f} m, but the background is {background_m:.2f} m away: no room "
                               "for a depth step")
    out = []
    for d in rng.permutation(np.linspace(d_min, d_max, n)):
        # the largest offsets that keep the plate in both (ideal) images; drawn, then checked with distortion
        room_x = min((min(K.cx, K.width - 1 - K.cx) - BORDER_PX) / K.fx for K in (color, depth)) * d - hw
        room_y = min((min(K.cy, K.height - 1 - K.cy) - BORDER_PX) / K.fy for K in (color, depth)) * d - hh
        turn = rotation_about_axis(np.array([0.0, 0.0, 1.0]), math.radians(tilt_deg) * rng.choice([-1.0, 1.0]))
        outline = flat @ turn.T
        p_cam = np.array([0.0, 0.0, d])  # the centred placement fits (d >= d_min)
        for shrink in np.linspace(1.0, 0.0, 21):
            trial = np.array([*(rng.uniform(-1.0, 1.0, 2) * shrink * np.maximum([room_x, room_y], 0.0)), d])
            if _fits(outline + trial, color, distort=True) and \
                    _fits(outline + trial, depth, distort=False):
                p_cam = trial
                break
        T_world_target = np.eye(4)
        T_world_target[:3, :3], T_world_target[:3, 3] = T[:3, :3] @ turn @ FLIP, T[:3, :3] @ p_cam + T[:3, 3]
        out.append((T_world_target, float(d)))
    return out


def calibrate_color_depth(cell: _TargetCell, camera: str = "overhead", n_measurements: int = 10,
                          method: Literal["paper", "lstsq"] = "paper",
                          color_intrinsics: CameraIntrinsics | None = None, seed: int = 0,
                          size_m: tuple[float, float] | None = None, tilt_deg: float = 0.0) -> ColorDepthCalibration:
    """Eq (1) of ``camera`` measured the paper's way: the plate at ``n_measurements`` placements.

    The cell holds the board's white backing plate (``size_m``; None: the cell's board) facing the camera,
    sides along the image axes (or ``tilt_deg`` off them), at distances and offsets drawn with ``seed``
    (see :func:`target_poses`);
    each capture gives the plate's four corners in both images (:func:`find_rectangle_color`,
    :func:`find_rectangle_depth`) and :func:`fit_color_depth_map` fits all corners. The bin should be empty
    and the robot out of the view (at home). The board is put away at the end.

    Args:
        cell: a :class:`~binpick.cell.sim.cell.SimCell` (anything with ``capture``, ``show_board`` and, for
            ``size_m=None``, ``board_size_m``).
        camera: an RGB-D camera with a separate depth sensor (``depth_size_px``); a depth image registered
            to the colour pixels needs no map (ConfigError).
        n_measurements: placements (the paper measures 10 times).
        method: ``"paper"`` or ``"lstsq"``.
        color_intrinsics: the colour camera model to undistort with (e.g. a ``binpick calibrate camera``
            result); None: the frame's.
        seed: draws the placements.
        size_m: the plate's outline, metres; None: the cell board's backing plate.
        tilt_deg: 0 keeps the sides parallel to the image borders, as the paper does; a small turn
            (e.g. 1.5°) about the optical axis makes each side cross many pixel rows, which locates it to a
            fraction of a pixel in the blocky depth image too (the slanted-edge trick): in the cell's
            640x480 / 320x240 test the map's error falls from about 0.2 to 0.03 depth pixels.
    """
    if n_measurements < 2:
        raise ConfigError(f"n_measurements must be >= 2, got {n_measurements}")
    from binpick.cell.interface import depth_intrinsics

    cell.show_board(None)
    frame = cell.capture(camera)
    if frame.depth_m is None:
        raise ConfigError(f"camera {camera!r} gives no depth: the colour-depth map is of an RGB-D camera "
                          f"(--set cameras.{camera}.has_depth=true)")
    depth_intr = depth_intrinsics(frame)
    if depth_intr is frame.intrinsics:
        raise ConfigError(f"camera {camera!r} has no separate depth sensor: its depth is registered to the colour "
                          f"pixels and needs no map; give it one with --set cameras.{camera}.depth_size_px=[512,424]")
    if size_m is None:
        size_m = tuple(cell.board_size_m)
    color = color_intrinsics or frame.intrinsics
    valid = frame.depth_m[np.isfinite(frame.depth_m) & (frame.depth_m > 0)]
    background = float(np.percentile(valid, 5)) if valid.size else 10.0
    poses = target_poses(frame.T_base_camera, color.without_distortion(), depth_intr, size_m, background,
                         n_measurements, np.random.default_rng(seed), tilt_deg)
    views = []
    try:
        for T_world_target, d in poses:
            cell.show_board(T_world_target)
            f = cell.capture(camera)
            views.append(RectangleView(find_rectangle_color(f.rgb, color),
                                       find_rectangle_depth(f.depth_m, d - 0.05, d + 0.03), d))
    finally:
        cell.show_board(None)
    uv_c = np.concatenate([v.uv_color_px for v in views])
    uv_d = np.concatenate([v.uv_depth_px for v in views])
    cmap = fit_color_depth_map(uv_c, uv_d, method=method)
    res = np.linalg.norm(cmap.apply(uv_c) - uv_d, axis=1)
    return ColorDepthCalibration(camera, cmap, color, (depth_intr.width, depth_intr.height), method,
                                 float(np.sqrt(np.mean(res ** 2))), float(res.max()), uv_c, uv_d,
                                 np.array([v.side_scales for v in views]))

