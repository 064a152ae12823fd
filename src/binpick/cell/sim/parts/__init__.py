"""Part library for the simulated bin-picking cell: built-in parametric parts and mesh import.

Pure numpy / trimesh / CoACD (no MuJoCo). Everything is in metres, in the
part frame (origin at the centre of mass). Entry point: :func:`load_part`.
"""

from binpick.cell.sim.parts.builtin import builtin_part_names
from binpick.cell.sim.parts.convex_decomposition import DecompositionParams, default_cache_dir
from binpick.cell.sim.parts.geometry import Hull, PartGeometry
from binpick.cell.sim.parts.library import is_mesh_path, load_part
from binpick.cell.sim.parts.mesh_import import load_mesh_part
from binpick.cell.sim.parts.suction_sites import find_suction_sites

__all__ = [
    "DecompositionParams",
    "Hull",
    "PartGeometry",
    "builtin_part_names",
    "default_cache_dir",
    "find_suction_sites",
    "is_mesh_path",
    "load_mesh_part",
    "load_part",
]
