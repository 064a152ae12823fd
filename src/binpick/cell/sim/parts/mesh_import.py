"""Load a user's part mesh (a ``parts`` entry that is a path: a watertight STL or OBJ) as a :class:`PartGeometry`.

Steps: read with trimesh (a scene of several meshes is concatenated), check it
is non-empty, watertight and has volume, orient faces outward, guess units
(largest extent > 1.0 means millimetres: scale by 0.001), check the size,
recentre on the centre of mass. The mesh's own axes are kept (no principal-axis
rotation), so "up" is whatever the CAD file calls +z. Collision: the mesh's
hull if convex, else a cached CoACD decomposition. Units: metres.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import trimesh

from binpick.cell.sim.parts.convex_decomposition import DecompositionParams, decompose_cached
from binpick.cell.sim.parts.geometry import PartGeometry, make_part
from binpick.cell.sim.parts.primitives import convex_hull
from binpick.cell.sim.parts.suction_sites import find_suction_sites
from binpick.errors import MeshError

MM_THRESHOLD = 1.0  # a largest extent above this (in file units) means the file is in millimetres
MIN_EXTENT_M, MAX_EXTENT_M = 0.005, 0.400
IMPORTED_RGBA = (0.86, 0.62, 0.22, 1.0)  # amber plastic, distinct from every built-in
_EXPORT_HINT = "export the part as a closed solid in STL (binary or ASCII) or OBJ"


def file_sha256(path: Path) -> str:
    """Hex sha256 of the file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _stl_is_plausible(path: Path) -> bool:
    """True for a binary STL whose size matches its triangle count or text starting with 'solid'."""
    data = path.read_bytes()
    if len(data) >= 84 and len(data) == 84 + 50 * int.from_bytes(data[80:84], "little"):
        return True
    head = data[:512].lstrip()
    try:
        head.decode("ascii")
    except UnicodeDecodeError:
        return False
    return head[:5].lower() == b"solid"


def read_mesh(path: Path) -> trimesh.Trimesh:
    """Read ``path`` as one watertight, outward-oriented mesh with positive volume (file units).

    Raises:
        MeshError: the file is missing or unreadable, or the mesh is empty,
            not watertight or has no volume; the message names the file and the fix.
    """
    if not path.is_file():
        raise MeshError(f"part mesh {path} does not exist; give the path of an STL or OBJ file")
    if path.suffix.lower() == ".stl" and not _stl_is_plausible(path):
        raise MeshError(f"part mesh {path} is not a valid STL file; {_EXPORT_HINT}")
    try:
        loaded = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types on bad input
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0][:120]
        raise MeshError(f"part mesh {path} could not be read ({reason}); {_EXPORT_HINT}") from exc
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))))
    if not isinstance(loaded, trimesh.Trimesh) or len(faces) == 0:
        raise MeshError(f"part mesh {path} contains no triangles; {_EXPORT_HINT}")
    # A plain mesh (no UVs/normals) so vertices merge by position only.
    vertices = np.asarray(loaded.vertices, np.float64)
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=True)
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    if len(mesh.faces) == 0 or not mesh.is_watertight:
        bad = int(np.sum(counts != 2))
        raise MeshError(
            f"part mesh {path} is not watertight ({bad} open or non-manifold edges); "
            "repair it (e.g. close holes in MeshLab/Blender) or export a closed solid"
        )
    with np.errstate(invalid="ignore", divide="ignore"):  # trimesh divides by a zero volume
        if not mesh.is_winding_consistent:
            mesh.fix_normals()
        if mesh.volume < 0:
            mesh.invert()
        volume = float(mesh.volume)
    extent = float(np.ptp(mesh.vertices, axis=0).max())
    if not volume > 1e-9 * extent**3:
        raise MeshError(
            f"part mesh {path} encloses no volume (a flat or inside-out surface); {_EXPORT_HINT}"
        )
    return mesh


def unit_scale(largest_extent: float) -> float:
    """Scale from file units to metres: 0.001 if ``largest_extent`` > 1.0 (millimetres), else 1."""
    return 0.001 if largest_extent > MM_THRESHOLD else 1.0


def load_mesh_part(
    path: Path,
    *,
    cup_radius_m: float = 0.015,
    cache_dir: Path | None = None,
    params: DecompositionParams = DecompositionParams(),
) -> PartGeometry:
    """Load a mesh file as a part: name = file stem, frame = the file's axes at the centre of mass.

    ``source`` is ``"file:<abs path>#sha256=<hex>"`` plus ``";scale=0.001"`` when
    the file was read as millimetres. ``symmetric_about_z`` is False (unknown).
    CoACD hulls are cached under ``cache_dir`` (see ``default_cache_dir``).

    Raises:
        MeshError: unreadable / empty / non-watertight / zero-volume mesh, or a
            largest extent (after unit scaling) outside [5 mm, 400 mm].
    """
    path = Path(path).expanduser().resolve()
    mesh = read_mesh(path)
    sha = file_sha256(path)
    scale = unit_scale(float(np.ptp(mesh.vertices, axis=0).max()))
    vertices = np.asarray(mesh.vertices, np.float64) * scale
    size = float(np.ptp(vertices, axis=0).max())
    if not MIN_EXTENT_M <= size <= MAX_EXTENT_M:
        raise MeshError(
            f"part mesh {path} is {size * 1000:.1f} mm across (largest extent, files larger than "
            f"{MM_THRESHOLD:g} unit are read as millimetres); the accepted size is "
            f"{MIN_EXTENT_M * 1000:.0f} mm to {MAX_EXTENT_M * 1000:.0f} mm, "
            "rescale and re-export it"
        )
    faces = np.asarray(mesh.faces, np.int32)
    solid = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    vertices = vertices - np.asarray(solid.center_mass)
    if solid.is_convex:
        hulls = [convex_hull(vertices)]
    else:
        hulls = decompose_cached(
            vertices, faces, file_sha256=sha, cache_dir=cache_dir, params=params
        )
    sites, normals = find_suction_sites(vertices, faces, cup_radius_m)
    source = f"file:{path}#sha256={sha}" + (f";scale={scale:g}" if scale != 1.0 else "")
    return make_part(
        name=path.stem,
        vertices=vertices,
        faces=faces,
        hulls=hulls,
        sites=sites,
        normals=normals,
        rgba=IMPORTED_RGBA,
        symmetric_about_z=False,
        source=source,
        recentre=False,
    )
