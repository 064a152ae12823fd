"""The single entry point: :func:`load_part` turns a built-in name or a mesh path into a part."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from binpick.cell.sim.parts.builtin import BUILTIN_PARTS, builtin_part_names
from binpick.cell.sim.parts.geometry import PartGeometry
from binpick.cell.sim.parts.mesh_import import load_mesh_part
from binpick.errors import ConfigError, UnknownNameError

MESH_SUFFIXES = (".stl", ".obj")


def is_mesh_path(name_or_path: str | PathLike[str]) -> bool:
    """True if the argument names an existing file or ends in .stl / .obj (any case)."""
    text = str(name_or_path)
    return text.lower().endswith(MESH_SUFFIXES) or Path(text).expanduser().is_file()


def load_part(
    name_or_path: str | PathLike[str],
    *,
    cup_radius_m: float = 0.015,
    cache_dir: str | PathLike[str] | None = None,
) -> PartGeometry:
    """Load a built-in part by name or a part mesh by path.

    Args:
        name_or_path: one of :func:`builtin_part_names`, or a path to a
            watertight STL/OBJ (an existing file, or any string ending in .stl/.obj).
        cup_radius_m: suction cup radius (metres) used to pick suction sites.
        cache_dir: where convex decompositions of imported meshes are cached;
            default ``$BINPICK_CACHE/convex`` or ``~/.cache/binpick/convex``.

    Raises:
        UnknownNameError: not a path and not a built-in name (lists the valid names).
        MeshError: the mesh file is missing, unreadable or unusable.
        ConfigError: ``cup_radius_m`` is not positive.
    """
    if not cup_radius_m > 0:
        raise ConfigError(f"cup radius must be positive, got {cup_radius_m!r} m")
    if is_mesh_path(name_or_path):
        cache = Path(cache_dir) if cache_dir is not None else None
        return load_mesh_part(Path(name_or_path), cup_radius_m=cup_radius_m, cache_dir=cache)
    name = str(name_or_path)
    factory = BUILTIN_PARTS.get(name)
    if factory is None:
        raise UnknownNameError("part", name, builtin_part_names())
    return factory(cup_radius_m)
