"""What seed 001's pose dataset is gathered with: its capture config, camera and part (§6.1)."""

from __future__ import annotations

from dataclasses import dataclass

from binpick.collect.records import check_lights, check_range
from binpick.errors import ConfigError, UnknownNameError

__all__ = ["CAMERA", "DEFAULT_PART", "PoseCaptureConfig"]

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


@dataclass(frozen=True)
class PoseCaptureConfig:
    """How the pose dataset is gathered (thesis §6.1: 1,726 images, camera tilted up to 45°).

    Attributes:
        n_samples: images (thesis: 1,726); more is one field.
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
        lights: light presets cycled over the placements (the ring light is always on); names of the
            stager's :attr:`~binpick.collect.stager.Stager.light_presets`, checked when capturing.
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
        check_range("neighbours", self.neighbours, 0, 12)
        check_range("distance_m", self.distance_m, 0.05, 2.0)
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
        check_lights(self.lights)
