"""The part types of a simulated cell: one geometry per distinct part spec, keyed by an MJCF-safe name."""

from __future__ import annotations

import logging
import re

from binpick.cell.sim.parts import PartGeometry, load_part

__all__ = ["load_part_types"]

log = logging.getLogger(__name__)


def load_part_types(specs: tuple[str, ...], cup_radius_m: float,
                    warn_unpickable: bool = True) -> dict[str, PartGeometry]:
    """Geometry per distinct part spec (a built-in name or a mesh path), keyed by an MJCF-safe unique name;
    suction sites fitted for a cup of ``cup_radius_m`` metres. ``warn_unpickable`` logs a part without
    any (a suction cell cannot pick it)."""
    out: dict[str, PartGeometry] = {}
    for spec in dict.fromkeys(specs):
        geo = load_part(spec, cup_radius_m=cup_radius_m)
        if warn_unpickable and len(geo.suction_sites) == 0:
            log.warning(
                "part %s has no flat face where the %.0f mm suction cup fits: it cannot be picked by suction; "
                "a smaller cup may fit (tool.cup_radius_m=0.008), or the jaw gripper (tool.kind=jaw)",
                geo.name, 2e3 * cup_radius_m,
            )
        key = re.sub(r"[^A-Za-z0-9_]", "_", geo.name) or "part"
        while key in out:
            key += "_"
        out[key] = geo
    return out
