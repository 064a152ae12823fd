"""Typed, frozen configuration of a cut-and-paste synthesis run.

Every field is saved in ``manifest.json`` with the dataset (``to_dict``), and
``SynthConfig.from_dict(manifest["config"])`` rebuilds the same config.
Angles are degrees here (the edge of the library); lengths are metres.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from binpick.errors import ConfigError
from binpick.synth.variants import get_variant

__all__ = ["AugmentConfig", "SynthConfig", "series1_config", "series2_config", "variant_config"]

Range = tuple[float, float]
IntRange = tuple[int, int]


def _check_range(name: str, r: Range, lo: float | None = None, hi: float | None = None) -> Range:
    if len(r) != 2 or r[0] > r[1]:
        raise ConfigError(f"{name} must be a (low, high) pair with low <= high, got {r!r}")
    if (lo is not None and r[0] < lo) or (hi is not None and r[1] > hi):
        raise ConfigError(f"{name} must lie in [{lo}, {hi}], got {r!r}")
    return (type(r[0])(r[0]), type(r[1])(r[1]))


def _check_prob(name: str, p: float) -> None:
    if not 0.0 <= float(p) <= 1.0:
        raise ConfigError(f"{name} is a probability and must be in [0, 1], got {p!r}")


@dataclass(frozen=True)
class AugmentConfig:
    """Per-sample augmentation: each ``p_*`` is the chance the step is applied.

    Photometric steps touch the image only; flips move the image, masks,
    instance maps and every label (paste points, (m, n), rotation).

    Attributes:
        brightness: additive offset range, fraction of full scale (0.1 = +25.5 DN).
        contrast: gain range about mid-grey 127.5.
        gamma: exponent range on [0, 1] intensities.
        noise_sigma: Gaussian noise standard deviation range, DN (0–255).
        blur_sigma: Gaussian blur standard deviation range, pixels.
    """

    p_brightness: float = 0.0
    brightness: Range = (-0.15, 0.15)
    p_contrast: float = 0.0
    contrast: Range = (0.8, 1.25)
    p_gamma: float = 0.0
    gamma: Range = (0.8, 1.25)
    p_channel_shuffle: float = 0.0
    p_noise: float = 0.0
    noise_sigma: Range = (2.0, 8.0)
    p_blur: float = 0.0
    blur_sigma: Range = (0.5, 1.5)
    p_hflip: float = 0.0
    p_vflip: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name.startswith("p_"):
                _check_prob(f.name, getattr(self, f.name))
        _check_range("brightness", self.brightness, -1.0, 1.0)
        _check_range("contrast", self.contrast, 0.0)
        _check_range("gamma", self.gamma, 1e-3)
        _check_range("noise_sigma", self.noise_sigma, 0.0)
        _check_range("blur_sigma", self.blur_sigma, 0.0)


@dataclass(frozen=True)
class SynthConfig:
    """One synthesis run (paper §3.1, plus the extensions listed below).

    Attributes:
        level: 1 = series 1 (label = paste point (m, n)); 2 = series 2 (label = class mask).
        n_x, n_y: paste grid size, eq (10)–(11).
        n_theta: rotations per cut-out, eq (12).
        keep_fraction: p, the fraction of the n_x·n_y·n_θ combinations kept (at random).
        grid: ``"paper"`` uses ``i = 1..n_x`` exactly as eq (10) (the last column lies on
            the right edge, so that part is half outside); ``"centered"`` uses ``i - 1/2``.
        eta_x_form: ``"pixel"`` uses ``m_back / m_obj`` in eq (1)/(8); ``"printed"`` uses
            the printed ``h_back / h_obj`` (see :mod:`binpick.synth.resize`).
        image_size: output ``(width, height)``; None keeps each background's size.
        extra_parts: (min, max) additional target parts per image, random pose and class.
        interferents: (min, max) non-target cut-outs per image (never labelled).
        stains: (min, max) procedural stains per image, drawn on the background.
        primary_z: ``"top"`` draws the grid (primary) part last; ``"random"`` puts it
            at a random depth among the other parts and interferents.
        write_masks / write_instances: also write ``masks/`` (class ids) and
            ``instances/`` (uint16 instance ids). None = on for level 2, off for level 1.
        png_compression: zlib level 0–9 of every PNG.
        png_strategy: zlib strategy of the RGB images: ``"huffman"`` (Huffman only: faster and
            smaller on photos, whose noise defeats LZ77 matching) or ``"default"``.
        max_samples: keep at most this many samples (the first ones), None = all.
        seed: everything random derives from it; same seed → byte-identical dataset.
        variant: seed 000's dataset variant ``"A"``–``"D"`` this config was made for
            (:mod:`binpick.synth.variants`), recorded only; None = no preset.
    """

    level: Literal[1, 2] = 1
    n_x: int = 20
    n_y: int = 20
    n_theta: int = 12
    keep_fraction: float = 0.5
    grid: Literal["paper", "centered"] = "paper"
    eta_x_form: Literal["pixel", "printed"] = "pixel"
    image_size: tuple[int, int] | None = (256, 256)
    extra_parts: IntRange = (0, 0)
    interferents: IntRange = (0, 0)
    stains: IntRange = (0, 0)
    primary_z: Literal["top", "random"] = "top"
    write_masks: bool | None = None
    write_instances: bool | None = None
    png_compression: int = 1
    png_strategy: Literal["default", "huffman"] = "huffman"
    max_samples: int | None = None
    seed: int = 0
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    variant: str | None = None

    def __post_init__(self) -> None:
        if self.level not in (1, 2):
            raise ConfigError(f"level must be 1 (series 1, point labels) or 2 (series 2, masks), got {self.level!r}")
        for name in ("n_x", "n_y", "n_theta"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
        if not 0.0 < float(self.keep_fraction) <= 1.0:
            raise ConfigError(f"keep_fraction p must be in (0, 1], got {self.keep_fraction!r}")
        if self.grid not in ("paper", "centered"):
            raise ConfigError(f"grid must be 'paper' or 'centered', got {self.grid!r}")
        if self.eta_x_form not in ("pixel", "printed"):
            raise ConfigError(f"eta_x_form must be 'pixel' or 'printed', got {self.eta_x_form!r}")
        if self.primary_z not in ("top", "random"):
            raise ConfigError(f"primary_z must be 'top' or 'random', got {self.primary_z!r}")
        if self.png_strategy not in ("default", "huffman"):
            raise ConfigError(f"png_strategy must be 'default' or 'huffman', got {self.png_strategy!r}")
        if self.image_size is not None:
            w, h = self.image_size
            if int(w) < 8 or int(h) < 8:
                raise ConfigError(f"image_size must be (width, height) of at least 8 px, got {self.image_size!r}")
            object.__setattr__(self, "image_size", (int(w), int(h)))
        for name in ("extra_parts", "interferents", "stains"):
            r = getattr(self, name)
            if len(r) != 2 or int(r[0]) < 0 or int(r[0]) > int(r[1]):
                raise ConfigError(f"{name} must be a (min, max) pair of counts with 0 <= min <= max, got {r!r}")
            object.__setattr__(self, name, (int(r[0]), int(r[1])))
        if not 0 <= int(self.png_compression) <= 9:
            raise ConfigError(f"png_compression must be 0–9, got {self.png_compression!r}")
        if self.max_samples is not None and int(self.max_samples) < 1:
            raise ConfigError(f"max_samples must be >= 1 or None, got {self.max_samples!r}")
        if self.variant is not None:
            object.__setattr__(self, "variant", get_variant(self.variant).name)
        if isinstance(self.augment, dict):
            object.__setattr__(self, "augment", AugmentConfig(**_tuples(self.augment)))

    @property
    def masks_on(self) -> bool:
        return self.level == 2 if self.write_masks is None else bool(self.write_masks)

    @property
    def instances_on(self) -> bool:
        return self.level == 2 if self.write_instances is None else bool(self.write_instances)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (tuples become lists)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SynthConfig:
        """Inverse of :meth:`to_dict`; unknown keys are a :class:`ConfigError`."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"unknown synthesis config keys {unknown}; valid keys: {', '.join(sorted(names))}")
        return cls(**_tuples(d))


def _tuples(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}


def series1_config(**overrides: Any) -> SynthConfig:
    """Paper §3.2 series 1: n_x = n_y = 20, n_θ = 12, p = 0.5 → 2,400 images of 256×256."""
    return SynthConfig(**{"level": 1, "n_x": 20, "n_y": 20, "n_theta": 12, "keep_fraction": 0.5,
                          "image_size": (256, 256), **overrides})


def series2_config(**overrides: Any) -> SynthConfig:
    """Series 2: n_x = n_y = 10, n_θ = 12, p = 0.5 → 600 images at the background size, class masks."""
    return SynthConfig(**{"level": 2, "n_x": 10, "n_y": 10, "n_theta": 12, "keep_fraction": 0.5,
                          "image_size": None, **overrides})


def variant_config(name: str, level: int, *, has_interferents: bool = True, **overrides: Any) -> SynthConfig:
    """The :class:`SynthConfig` of seed 000's dataset variant ``name`` (:mod:`binpick.synth.variants`) at ``level``.

    The paper's level defaults (series 1 or 2), plus the variant's interferent and
    stain counts; ``has_interferents=False`` (no interferent cut-outs available)
    keeps the stains and drops the cut-outs. ``overrides`` win over everything.
    """
    v = get_variant(name)
    base: dict[str, Any] = {"variant": v.name, "stains": v.stains,
                            "interferents": v.interferents if has_interferents else (0, 0)}
    return (series1_config if level == 1 else series2_config)(**{**base, **overrides})
