"""Dataset variants A–D of seed 000 §4.1 / Table 1, as presets of ``binpick synth``.

==========  =================================================================
variant     what it is made of
==========  =================================================================
``A``       one background, strong light (``strong.png``; else the brightest)
``B``       one background, weak light (``weak.png``; else the darkest)
``C``       eight backgrounds under varied light (no interferents)
``D``       eight backgrounds under varied light, plus interferents: cut-outs of
            non-target objects (``interferents/`` of the photo folder) and
            procedural stains
==========  =================================================================

Every background is combined with every grid point and rotation (eq 10–12), so
C and D hold eight times the samples of A and B, as in the paper ("the amount
of data in data sets C and D is eight times that of data sets A and B").

Background choice for C and D: the presets ``strong``, ``weak``, ``mixed`` first,
then the other backgrounds by file name (``binpick photos`` writes
``varied_01.png``…), at most eight. A part is cut out of its photo under the
variant's light where one was shot (B: ``<camera>_weak.png``), else under the
first light available (``strong`` first).

:func:`binpick.synth.config.variant_config` turns a variant into the
:class:`~binpick.synth.config.SynthConfig` of a level.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from binpick.errors import UnknownNameError

__all__ = ["DatasetVariant", "VARIANTS", "VARIANT_NAMES", "DEFAULT_VARIANT", "get_variant", "select_backgrounds",
           "PRESET_ORDER"]

IntRange = tuple[int, int]
PRESET_ORDER = ("strong", "weak", "mixed")  # the cell's light presets, in the order C/D take them


@dataclass(frozen=True)
class DatasetVariant:
    """One of seed 000's training sets.

    Attributes:
        name: ``"A"``…``"D"``.
        description: one line, recorded in the manifest.
        backgrounds: ``"strong"`` / ``"weak"``: one background of that light; ``"varied"``: several.
        n_backgrounds: how many backgrounds the variant asks for.
        interferents: (min, max) non-target cut-outs per image (needs ``interferents/`` photos).
        stains: (min, max) procedural stains per image.
    """

    name: str
    description: str
    backgrounds: Literal["strong", "weak", "varied"]
    n_backgrounds: int
    interferents: IntRange = (0, 0)
    stains: IntRange = (0, 0)

    @property
    def wants_interferents(self) -> bool:
        return self.interferents[1] > 0

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "description": self.description, "backgrounds": self.backgrounds,
                "n_backgrounds": self.n_backgrounds, "interferents": list(self.interferents),
                "stains": list(self.stains)}


VARIANTS: dict[str, DatasetVariant] = {
    "A": DatasetVariant("A", "one background under strong light", "strong", 1),
    "B": DatasetVariant("B", "one background under weak light", "weak", 1),
    "C": DatasetVariant("C", "eight backgrounds under varied light", "varied", 8),
    "D": DatasetVariant("D", "eight backgrounds under varied light, interferents (non-target cut-outs and stains)",
                        "varied", 8, interferents=(0, 2), stains=(0, 3)),
}
VARIANT_NAMES = tuple(VARIANTS)
DEFAULT_VARIANT = "D"  # the richest: what the two-level recipe trains on


def get_variant(name: str) -> DatasetVariant:
    """The variant called ``name`` (case-insensitive); :class:`UnknownNameError` otherwise."""
    v = VARIANTS.get(str(name).upper())
    if v is None:
        raise UnknownNameError("dataset variant", str(name), VARIANT_NAMES)
    return v


def _brightness(path: Path) -> float:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    return -1.0 if img is None else float(img.mean())


def select_backgrounds(paths: Sequence[Path], variant: DatasetVariant) -> tuple[tuple[Path, ...], list[str]]:
    """The backgrounds ``variant`` uses among ``paths`` (``<light>.png`` files), and warnings.

    A and B take ``strong.png`` / ``weak.png``, or else the brightest / darkest
    background (a warning says so). C and D take the presets first, then the
    rest by name, at most ``n_backgrounds``; fewer than that is a warning.
    """
    paths = sorted(Path(p) for p in paths)
    # ``<light>@<where>.png`` is the same light from another camera pose: it goes with ``<light>.png``.
    by_light: dict[str, list[Path]] = {}
    for p in paths:
        by_light.setdefault(p.stem.split("@")[0], []).append(p)
    heads = sorted((Path(ps[0]).with_name(f"{light}.png") for light, ps in by_light.items()))
    chosen_heads, warnings = _select_lights(heads, variant)
    chosen = tuple(p for h in chosen_heads for p in by_light[h.stem])
    return chosen, warnings


def _select_lights(paths: list[Path], variant: DatasetVariant) -> tuple[tuple[Path, ...], list[str]]:
    warnings: list[str] = []
    if not paths:
        return (), warnings
    if variant.backgrounds in ("strong", "weak"):
        named = [p for p in paths if p.stem == variant.backgrounds]
        if named:
            return (named[0],), warnings
        pick = (max if variant.backgrounds == "strong" else min)(paths, key=_brightness)
        warnings.append(f"variant {variant.name}: no {variant.backgrounds}.png background; using the "
                        f"{'brightest' if variant.backgrounds == 'strong' else 'darkest'} one, {pick.name}")
        return (pick,), warnings
    rank = {n: i for i, n in enumerate(PRESET_ORDER)}
    ordered = sorted(paths, key=lambda p: (rank.get(p.stem, len(rank)), p.name))
    chosen = tuple(ordered[: variant.n_backgrounds])
    if len(chosen) < variant.n_backgrounds:
        warnings.append(f"variant {variant.name} asks for {variant.n_backgrounds} backgrounds under varied light; "
                        f"the folder has {len(chosen)} ({', '.join(p.name for p in chosen)}): shoot more "
                        "(`binpick photos`) or add <light>.png files")
    return chosen, warnings
