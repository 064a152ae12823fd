"""Typed configuration of the simulated cell. Saved with every artefact it produces."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from binpick.errors import ConfigError, UnknownNameError

CAMERA_NAMES: tuple[str, ...] = ("overhead", "wrist_left", "wrist_right", "wrist_center")
LIGHT_PRESETS: tuple[str, ...] = ("strong", "weak", "mixed")
TOOL_KINDS: tuple[str, ...] = ("suction", "jaw")

Dist5 = tuple[float, float, float, float, float]


@dataclass(frozen=True)
class DepthSensorModel:
    """How a camera's depth sensor fails (:mod:`binpick.cell.sim.depth_sensor`): an active stereo or
    structured-light sensor whose projector (or second camera) sits ``baseline_m`` along the camera's
    x axis. Holes (depth 0) where the projector cannot see the point (the shadow beside a near
    surface), on depth edges, on steep surfaces and on dark ones, in small speckle blobs; flying
    pixels between the two sides of a depth edge; depth quantised in steps of ``disparity_step_px`` of disparity
    (Δz = z² · q / (f · b)). The Gaussian noise (``CameraConfig.depth_noise_m``) comes on top.

    The defaults are matched to real RGB-D frames of bins (``binpick bench depth``): inside the bin,
    their holes near depth edges, on flat areas and their flying pixels. ``enabled=false`` gives
    the ideal render plus the Gaussian noise, as before the model existed.
    """

    enabled: bool = True
    baseline_m: float = 0.075  # projector offset along the camera's +x (negative: −x); 0: no shadows, no quantisation
    shadow_tol_m: float = 0.003  # a point is shadowed when the projector sees a surface this much nearer on its ray
    steep_angle_deg: float = 80.0  # incidence (surface normal to viewing ray) with a dropout probability of ½
    steep_softness_deg: float = 3.0  # width of the logistic rise of that probability
    dark_intensity: float = 0.06  # grey level (0..1 of the colour image) below which dark surfaces drop out
    dark_dropout: float = 0.8  # dropout probability of a black pixel (falls linearly to 0 at dark_intensity)
    speckle_fraction: float = 0.025  # expected share of pixels in random small hole blobs
    speckle_radius_px: int = 2  # radius of a speckle blob
    edge_step_m: float = 0.02  # a depth edge: 4-neighbours this far apart
    edge_dropout: float = 0.5  # dropout probability of a pixel on or near a depth edge (the match straddles it)
    edge_dropout_px: int = 1  # "near": within this many pixels of an edge pixel
    flying_fraction: float = 0.15  # share of the edge pixels that take a depth between the two sides
    disparity_step_px: float = 0.03125  # subpixel disparity step q (1/32 px); 0: no quantisation

    def __post_init__(self) -> None:
        checks = {
            "shadow_tol_m": self.shadow_tol_m >= 0, "steep_softness_deg": self.steep_softness_deg > 0,
            "steep_angle_deg": 0 < self.steep_angle_deg <= 90, "dark_intensity": 0 <= self.dark_intensity <= 1,
            "dark_dropout": 0 <= self.dark_dropout <= 1, "speckle_fraction": 0 <= self.speckle_fraction < 1,
            "speckle_radius_px": 0 <= self.speckle_radius_px <= 32, "edge_step_m": self.edge_step_m > 0,
            "edge_dropout": 0 <= self.edge_dropout <= 1, "edge_dropout_px": 0 <= self.edge_dropout_px <= 16,
            "flying_fraction": 0 <= self.flying_fraction <= 1, "disparity_step_px": self.disparity_step_px >= 0,
            "baseline_m": abs(self.baseline_m) <= 1.0,
        }
        for name, ok in checks.items():
            if not ok:
                raise ConfigError(f"depth_sensor.{name} = {getattr(self, name)} is out of range")


@dataclass(frozen=True)
class CameraConfig:
    """One camera: resolution, vertical field of view, lens distortion, noise.

    Depth (``has_depth``) is by default registered to the colour image: the same
    pixels and intrinsics. ``depth_size_px = (width, height)`` gives the camera a
    separate depth sensor instead, as a Kinect's (seed 003: 512 x 424 depth,
    1920 x 1080 colour): an ideal pinhole at the same pose (no lens distortion: a
    depth camera's image is usually delivered undistorted) with that size and
    ``depth_fovy_deg`` (None: the colour camera's ``fovy_deg``), with the same
    depth noise. Its frames then carry ``meta["depth_intrinsics"]``
    (:func:`binpick.cell.interface.depth_intrinsics`).
    The cell setting ``cameras.overhead.depth_size_px=512,424`` gives the overhead camera a Kinect's.
    A depth camera's ``depth_sensor`` (:class:`DepthSensorModel`, on by default) puts a real sensor's
    holes, flying pixels and quantisation into its depth, e.g. ``cameras.overhead.depth_sensor.baseline_m=0.075``
    or ``cameras.overhead.depth_sensor.enabled=false``.
    """

    name: str
    width: int = 640
    height: int = 480
    fovy_deg: float = 45.0
    dist: Dist5 = (0.0, 0.0, 0.0, 0.0, 0.0)  # OpenCV order k1, k2, p1, p2, k3
    noise_sigma_dn: float = 0.0  # gaussian sensor noise, 8-bit digital numbers
    has_depth: bool = False
    depth_noise_m: float = 0.0  # gaussian depth noise σ at 1 m; grows with the square of the depth
    depth_size_px: tuple[int, int] | None = None  # (width, height) of a separate depth sensor; None: registered
    depth_fovy_deg: float | None = None  # the separate depth sensor's vertical field of view; None: fovy_deg
    depth_sensor: DepthSensorModel = field(default_factory=DepthSensorModel)  # holes, flying pixels, quantisation

    def __post_init__(self) -> None:
        if self.name not in CAMERA_NAMES:
            raise UnknownNameError("camera", self.name, CAMERA_NAMES)
        if self.width < 16 or self.height < 16:
            raise ConfigError(f"camera {self.name}: resolution {self.width}x{self.height} is below 16x16")
        if not 5.0 <= self.fovy_deg <= 120.0:
            raise ConfigError(f"camera {self.name}: fovy_deg {self.fovy_deg} outside 5..120")
        if len(self.dist) != 5:
            raise ConfigError(f"camera {self.name}: dist needs 5 values k1,k2,p1,p2,k3")
        if self.depth_noise_m < 0:
            raise ConfigError(f"camera {self.name}: depth_noise_m must be >= 0, got {self.depth_noise_m}")
        if self.depth_size_px is not None:
            if not self.has_depth:
                raise ConfigError(f"camera {self.name}: depth_size_px needs a depth camera (has_depth=true)")
            if len(self.depth_size_px) != 2 or not all(16 <= int(v) <= 2048 for v in self.depth_size_px):
                raise ConfigError(f"camera {self.name}: depth_size_px {self.depth_size_px} must be (width, height) "
                                  "within 16..2048 pixels")
        elif self.depth_fovy_deg is not None:
            raise ConfigError(f"camera {self.name}: depth_fovy_deg is the separate depth sensor's; set its "
                              f"depth_size_px too (e.g. cameras.{self.name}.depth_size_px=512,424)",
                              setting=(f"cameras.{self.name}.depth_size_px", "512,424"))
        if self.depth_fovy_deg is not None and not 5.0 <= self.depth_fovy_deg <= 120.0:
            raise ConfigError(f"camera {self.name}: depth_fovy_deg {self.depth_fovy_deg} outside 5..120")


def default_cameras() -> tuple[CameraConfig, ...]:
    return (
        # 1.0 m above the bin floor; sees the whole 0.50 x 0.40 m bin with margin.
        # depth noise: a time-of-flight camera's ~1.5 mm at 1 m (Azure Kinect NFOV: σ ≤ 17 mm spec, ~1–2 mm typical)
        CameraConfig("overhead", 640, 480, 28.5, (-0.08, 0.03, 0.0005, -0.0004, 0.0), has_depth=True,
                     depth_noise_m=0.0015),
        CameraConfig("wrist_left", 640, 480, 45.0, (-0.12, 0.05, 0.0008, -0.0006, 0.0)),
        CameraConfig("wrist_right", 640, 480, 45.0, (-0.11, 0.045, -0.0005, 0.0007, 0.0)),
        CameraConfig("wrist_center", 640, 480, 50.0, (-0.10, 0.03, 0.0, 0.0, 0.0)),
    )


@dataclass(frozen=True)
class BinConfig:
    """The bin (open box) on the table, its output tray and where they stand."""

    center_xy_m: tuple[float, float] = (0.45, 0.0)
    inner_size_m: tuple[float, float] = (0.50, 0.40)
    wall_height_m: float = 0.15
    wall_thickness_m: float = 0.012
    floor_thickness_m: float = 0.01
    tray_center_xy_m: tuple[float, float] = (0.05, 0.50)
    tray_inner_size_m: tuple[float, float] = (0.30, 0.30)
    tray_wall_height_m: float = 0.08


@dataclass(frozen=True)
class ToolGeometry:
    """The tool on the flange, metres, in the flange frame (+z out of the tool).

    ``kind`` picks a suction cup (the default) or a parallel-jaw gripper
    (the cell setting ``tool.kind=jaw``); both hang on the same rod under the same camera
    bar, and both put the tool centre point ``lip_offset_m`` out from the
    flange: on the cup's lip, or midway between the finger tips.

    A smaller cup (``tool.cup_radius_m=0.01``) suits parts with narrow faces.

    Jaw fields (unused by the suction tool): the fingers close along the tool's
    x axis; ``jaw_*_opening_m`` is the pad-to-pad distance. ``jaw_min_opening_m``
    > 0 models a gripper that "still has a distance when it is closed" (seed
    003: too thin a handle slips through). ``jaw_force_n`` bounds the squeeze
    of each pad; ``jaw_closing_speed_m_s`` is the rate at which the opening
    shrinks (both fingers together).
    """

    kind: Literal["suction", "jaw"] = "suction"
    cup_radius_m: float = 0.015
    cup_height_m: float = 0.012
    rod_radius_m: float = 0.008
    lip_offset_m: float = 0.235  # flange face to cup lip (suction) or finger tips (jaw)
    camera_offset_m: float = 0.045  # flange face to the camera bar's lenses
    stereo_baseline_m: float = 0.15
    center_camera_offset_y_m: float = 0.035
    jaw_max_opening_m: float = 0.085  # a Robotiq 2F-85-like stroke
    jaw_min_opening_m: float = 0.0
    finger_length_m: float = 0.045  # palm to finger tip, along the tool axis
    finger_width_m: float = 0.022  # pad width, across the closing direction (tool y)
    finger_thickness_m: float = 0.008  # along the closing direction (tool x)
    jaw_force_n: float = 40.0  # squeeze of each pad at most (position servo force limit)
    jaw_closing_speed_m_s: float = 0.1

    def __post_init__(self) -> None:
        if self.kind not in TOOL_KINDS:
            raise UnknownNameError("tool kind", self.kind, TOOL_KINDS)
        if self.kind == "jaw":  # the suction tool's fields are checked where they are used, as before
            self._check_jaw()

    def _check_jaw(self) -> None:
        for f in ("jaw_max_opening_m", "finger_length_m", "finger_width_m", "finger_thickness_m", "jaw_force_n",
                  "jaw_closing_speed_m_s"):
            if not getattr(self, f) > 0:
                raise ConfigError(f"tool.{f} = {getattr(self, f)} must be positive")
        if not 0.0 <= self.jaw_min_opening_m < self.jaw_max_opening_m:
            raise ConfigError(f"tool.jaw_min_opening_m = {self.jaw_min_opening_m} must be within "
                              f"0..jaw_max_opening_m ({self.jaw_max_opening_m})")
        if self.finger_length_m > self.lip_offset_m - self.camera_offset_m - 0.05:
            raise ConfigError(f"tool.finger_length_m = {self.finger_length_m} leaves no room for the palm and rod "
                              f"between the camera bar and the tips (lip_offset_m = {self.lip_offset_m})")

    def identity(self) -> dict[str, object]:
        """The fields that shape the tool in use (what a cache key of models made with it must hold):
        a suction tool's are the cup, rod and camera fields (no ``kind``: keys made before the jaw
        existed stay valid), a jaw's add its kind and the jaw fields and drop the cup's."""
        d = dataclasses.asdict(self)
        jaw = {"jaw_max_opening_m", "jaw_min_opening_m", "finger_length_m", "finger_width_m", "finger_thickness_m",
               "jaw_force_n", "jaw_closing_speed_m_s"}
        if self.kind == "suction":
            return {k: v for k, v in d.items() if k not in jaw | {"kind"}}
        return {k: v for k, v in d.items() if k not in {"cup_radius_m", "cup_height_m"}}

    @property
    def footprint_radius_m(self) -> float:
        """Radius around the tool axis that the tool's end may sweep, metres: the cup's rim,
        or the outer faces of the fully open fingers (any yaw)."""
        if self.kind == "suction":
            return self.cup_radius_m
        return float(np.hypot(self.jaw_max_opening_m / 2 + self.finger_thickness_m, self.finger_width_m / 2))


@dataclass(frozen=True)
class MotionLimits:
    """Cartesian speed and acceleration limits of tool moves (UR-like, modest)."""

    max_speed_m_s: float = 1.0
    max_accel_m_s2: float = 2.5
    max_angular_speed_rad_s: float = 2.0
    max_angular_accel_rad_s2: float = 6.0
    default_speed_m_s: float = 0.5
    settle_timeout_s: float = 0.5
    settle_tolerance_m: float = 0.0015


@dataclass(frozen=True)
class FaultConfig:
    """Fault injection for reliability tests; everything off by default."""

    corrupt_frame_rate: float = 0.0  # fraction of frames with a region from another shot
    suction_failure_rate: float = 0.0  # fraction of suction activations that never seal
    slip_rate: float = 0.0  # fraction of transports during which the part slips off
    bump_every_picks: int = 0  # shove the bin contents after every N sealed picks (0 = never)
    capture_failure_rate: float = 0.0  # fraction of captures that raise (half at once, half after a timeout)
    capture_timeout_s: float = 1.0  # how long a timed-out capture waits before it raises
    protective_stop_rate: float = 0.0  # fraction of arm moves that stop half-way on a protective stop

    def __post_init__(self) -> None:
        if not self.capture_timeout_s >= 0:
            raise ConfigError("faults.capture_timeout_s must be >= 0")
        for f in ("corrupt_frame_rate", "suction_failure_rate", "slip_rate", "capture_failure_rate",
                  "protective_stop_rate"):
            v = getattr(self, f)
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"faults.{f} = {v} must be within 0..1")
        if self.bump_every_picks < 0:
            raise ConfigError("faults.bump_every_picks must be >= 0")


@dataclass(frozen=True)
class SimCellConfig:
    """Everything that defines a simulated episode. Same config + seed → same scene."""

    parts: tuple[str, ...] = ("bracket",)  # built-in names or mesh paths; several → a mixture
    n_parts: int = 12
    light: str = "strong"
    contamination: bool = False
    shadows: bool = False
    seed: int = 0
    cameras: tuple[CameraConfig, ...] = field(default_factory=default_cameras)
    bin: BinConfig = field(default_factory=BinConfig)
    tool: ToolGeometry = field(default_factory=ToolGeometry)
    motion: MotionLimits = field(default_factory=MotionLimits)
    faults: FaultConfig = field(default_factory=FaultConfig)
    suction_gain_n: float = 10.0  # adhesion pull that closes the last millimetres onto a surface (gentle: light parts jump)
    suction_hold_force_n: float = 60.0  # pull-off force of a sealed cup (≈ 30 mm cup at −0.8 bar)
    seal_max_spread_m: float = 0.003  # lip-to-surface spread tolerated by the pressure switch
    timestep_s: float = 0.002
    control_dt_s: float = 0.02
    calibration: str | None = None  # a cell.yaml: the camera models the cell reports (None: the simulator's own)

    def __post_init__(self) -> None:
        if self.light not in LIGHT_PRESETS:
            raise UnknownNameError("light preset", self.light, LIGHT_PRESETS)
        if not 0 <= self.n_parts <= 60:
            raise ConfigError(f"n_parts = {self.n_parts} must be within 0..60")
        if not self.parts:
            raise ConfigError("at least one part type is needed (parts, e.g. bracket)", setting=("parts", "bracket"))
        names = [c.name for c in self.cameras]
        if sorted(names) != sorted(CAMERA_NAMES):
            raise ConfigError(f"cameras must be exactly {', '.join(CAMERA_NAMES)}; got {', '.join(names)}")

    def camera(self, name: str) -> CameraConfig:
        for c in self.cameras:
            if c.name == name:
                return c
        raise UnknownNameError("camera", name, CAMERA_NAMES)

    def to_dict(self) -> dict:
        """The config as plain data; a camera's unset depth-sensor fields (None), and its depth sensor
        model where it has no effect (no depth, or ``enabled=false``), are left out, so the dict, and
        every cache key made from it, is what it was before cameras could have them."""
        d = dataclasses.asdict(self)
        if d["calibration"] is None:
            del d["calibration"]
        for cam in d["cameras"]:
            for k in ("depth_size_px", "depth_fovy_deg"):
                if cam[k] is None:
                    del cam[k]
            if not (cam["has_depth"] and cam["depth_sensor"]["enabled"]):  # no effect: keys as before the model
                del cam["depth_sensor"]
        return d
