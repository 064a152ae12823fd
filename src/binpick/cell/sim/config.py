"""Typed configuration of the simulated cell. Saved with every artefact it produces."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from binpick.errors import ConfigError, UnknownNameError

CAMERA_NAMES: tuple[str, ...] = ("overhead", "wrist_left", "wrist_right", "wrist_center")
LIGHT_PRESETS: tuple[str, ...] = ("strong", "weak", "mixed")

Dist5 = tuple[float, float, float, float, float]


@dataclass(frozen=True)
class CameraConfig:
    """One camera: resolution, vertical field of view, lens distortion, noise."""

    name: str
    width: int = 640
    height: int = 480
    fovy_deg: float = 45.0
    dist: Dist5 = (0.0, 0.0, 0.0, 0.0, 0.0)  # OpenCV order k1, k2, p1, p2, k3
    noise_sigma_dn: float = 0.0  # gaussian sensor noise, 8-bit digital numbers
    has_depth: bool = False
    depth_noise_m: float = 0.0  # gaussian depth noise σ at 1 m; grows with the square of the depth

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
    """Dimensions of the suction tool, metres, in the flange frame (+z out).

    A smaller cup (``--set tool.cup_radius_m=0.01``) suits parts with narrow faces.
    """

    cup_radius_m: float = 0.015
    cup_height_m: float = 0.012
    rod_radius_m: float = 0.008
    lip_offset_m: float = 0.235  # flange face to cup lip
    camera_offset_m: float = 0.045  # flange face to the camera bar's lenses
    stereo_baseline_m: float = 0.15
    center_camera_offset_y_m: float = 0.035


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

    def __post_init__(self) -> None:
        for f in ("corrupt_frame_rate", "suction_failure_rate", "slip_rate"):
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

    def __post_init__(self) -> None:
        if self.light not in LIGHT_PRESETS:
            raise UnknownNameError("light preset", self.light, LIGHT_PRESETS)
        if not 0 <= self.n_parts <= 60:
            raise ConfigError(f"n_parts = {self.n_parts} must be within 0..60")
        if not self.parts:
            raise ConfigError("at least one part type is needed (e.g. --part bracket)")
        names = [c.name for c in self.cameras]
        if sorted(names) != sorted(CAMERA_NAMES):
            raise ConfigError(f"cameras must be exactly {', '.join(CAMERA_NAMES)}; got {', '.join(names)}")

    def camera(self, name: str) -> CameraConfig:
        for c in self.cameras:
            if c.name == name:
                return c
        raise UnknownNameError("camera", name, CAMERA_NAMES)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
