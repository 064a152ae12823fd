"""Convex decomposition of non-convex part meshes with CoACD, cached on disk.

CoACD is deterministic for a fixed seed, but takes from a fraction of a second
to minutes, so results are cached as ``.npz`` files keyed by the sha256 of the
mesh file's bytes plus the decomposition parameters (and a format version).
Hulls are stored in the part frame (metres, origin at the centre of mass).
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from binpick.cell.sim.parts.geometry import Hull
from binpick.cell.sim.parts.primitives import convex_hull

log = logging.getLogger(__name__)

CACHE_FORMAT = "binpick-convex-v1"
MIN_HULL_VOLUME_M3 = 1e-12  # pieces smaller than 0.001 mm^3 are dropped (degenerate for MuJoCo)


@dataclass(frozen=True)
class DecompositionParams:
    """Parameters passed to ``coacd.run_coacd`` (its meaning: see ``help(coacd.run_coacd)``)."""

    threshold: float = 0.05  # concavity threshold, relative to the mesh size
    max_convex_hull: int = 16
    seed: int = 0
    resolution: int = 2000
    preprocess_resolution: int = 50

    def cache_key(self, file_sha256: str) -> str:
        """Hex sha256 naming the cache entry for this file content and these parameters."""
        items = ";".join(f"{k}={v!r}" for k, v in sorted(asdict(self).items()))
        return hashlib.sha256(f"{CACHE_FORMAT}|{file_sha256}|{items}".encode()).hexdigest()


def default_cache_dir() -> Path:
    """``$BINPICK_CACHE/convex`` if the variable is set, else ``~/.cache/binpick/convex``."""
    root = os.environ.get("BINPICK_CACHE")
    return (Path(root) if root else Path.home() / ".cache" / "binpick") / "convex"


def decompose(vertices: np.ndarray, faces: np.ndarray, params: DecompositionParams) -> list[Hull]:
    """Run CoACD on a watertight mesh ((V,3) float64 m, (F,3) int) and return its convex pieces.

    Every piece is re-hulled (guaranteed convex, outward faces); degenerate
    pieces are dropped. Falls back to the mesh's own hull if none is left.
    """
    import coacd  # imported here: only non-convex mesh imports need it

    coacd.set_log_level("error")
    pieces = coacd.run_coacd(
        coacd.Mesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int32)),
        threshold=params.threshold,
        max_convex_hull=params.max_convex_hull,
        resolution=params.resolution,
        preprocess_resolution=params.preprocess_resolution,
        seed=params.seed,
    )
    hulls = []
    for pv, _pf in pieces:
        try:
            hv, hf = convex_hull(np.asarray(pv, np.float64))
        except Exception:  # noqa: BLE001 - qhull rejects flat pieces; they carry no volume
            continue
        tri = hv[hf]
        volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
        if volume > MIN_HULL_VOLUME_M3:
            hulls.append((hv, hf))
    if not hulls:
        log.warning("CoACD returned no usable piece; using the mesh's convex hull")
        hulls = [convex_hull(np.asarray(vertices, np.float64))]
    return hulls


def save_hulls(path: Path, hulls: list[Hull] | tuple[Hull, ...]) -> None:
    """Write hulls to ``path`` (.npz) atomically: a temp file in its folder, then os.replace."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(
                fh,
                format=np.array(CACHE_FORMAT),
                vertices=np.concatenate([v for v, _ in hulls]).astype(np.float64),
                faces=np.concatenate([f for _, f in hulls]).astype(np.int32),
                vertex_counts=np.array([len(v) for v, _ in hulls], dtype=np.int64),
                face_counts=np.array([len(f) for _, f in hulls], dtype=np.int64),
            )
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_hulls(path: Path) -> list[Hull] | None:
    """Hulls stored by :func:`save_hulls`, or None if the file is missing or unusable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["format"]) != CACHE_FORMAT or len(data["vertex_counts"]) == 0:
                return None
            vs = np.split(data["vertices"], np.cumsum(data["vertex_counts"])[:-1])
            fs = np.split(data["faces"], np.cumsum(data["face_counts"])[:-1])
    except Exception:  # noqa: BLE001 - a corrupt or foreign cache file is simply recomputed
        return None
    return [(np.asarray(v, np.float64), np.asarray(f, np.int32)) for v, f in zip(vs, fs)]


def decompose_cached(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    file_sha256: str,
    cache_dir: Path | None = None,
    params: DecompositionParams = DecompositionParams(),
) -> list[Hull]:
    """:func:`decompose`, reusing ``<cache_dir>/<key>.npz`` when present.

    ``cache_dir`` defaults to :func:`default_cache_dir`.

    ``file_sha256`` must identify the mesh content (the hex digest of the mesh
    file's bytes). A cache that cannot be written only logs a warning.
    """
    path = cache_path(file_sha256, cache_dir, params)
    cached = load_hulls(path)
    if cached is not None:
        return cached
    hulls = decompose(vertices, faces, params)
    try:
        save_hulls(path, hulls)
    except OSError as exc:
        log.warning("could not write convex-decomposition cache %s: %s", path, exc)
    return hulls


def cache_path(
    file_sha256: str,
    cache_dir: Path | None = None,
    params: DecompositionParams = DecompositionParams(),
) -> Path:
    """Where :func:`decompose_cached` stores the hulls of this file content."""
    return (cache_dir or default_cache_dir()) / f"{params.cache_key(file_sha256)}.npz"
