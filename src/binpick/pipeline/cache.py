"""One cache layout for every recipe's onboarding: content-hashed, atomically finished steps.

``cache_root() / <scope> / <step>-<key> /`` holds one step's artefacts (a photo
session, a dataset and its model, an empty-bin reference…). ``<scope>`` is the
recipe's name, or ``cell`` for what belongs to the cell alone; ``<key>`` is a
digest of everything the step depends on: binpick's version, the cell's
description (camera models, tool, bin), the parts' identities (a built-in name,
or a mesh's content hash), the step's configuration and the keys of the steps it
builds on. ``manifest.json`` is written last, atomically, with the sha-256 of
every file: a step without it is unfinished (its builder resumes), and a step
whose files no longer match it (truncated, corrupted) is rebuilt, never loaded.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from binpick import __version__
from binpick.atomic_io import write_json_atomic

__all__ = ["cache_root", "digest", "part_identity", "cached_step", "step_dir", "check_step", "MANIFEST",
           "recorded_steps"]

MANIFEST = "manifest.json"
Say = Callable[[str], None]
_RECORDERS: list[list[dict]] = []
_DEPTH = [0]  # how many builds are running (a step built inside another's build is nested)


@contextmanager
def recorded_steps() -> Iterator[list[dict]]:
    """Within the block, every :func:`cached_step` call appends ``{scope, step, folder, cached, build_s,
    nested}`` to the yielded list: ``build_s`` is the wall time its build took, now or when the cached copy
    was built (None for a copy older than that record; a resumed build counts its last run only);
    ``nested``: called from inside another step's build (its time is in that step's)."""
    steps: list[dict] = []
    _RECORDERS.append(steps)
    try:
        yield steps
    finally:
        _RECORDERS.remove(steps)


def _record(scope: str, step: str, folder: Path, cached: bool, build_s: float | None) -> None:
    for steps in _RECORDERS:
        steps.append({"scope": scope, "step": step, "folder": str(folder), "cached": cached, "build_s": build_s,
                      "nested": _DEPTH[0] > 0})


def cache_root() -> Path:
    """``$BINPICK_CACHE``, else ``~/.cache/binpick``."""
    return Path(os.environ.get("BINPICK_CACHE") or Path.home() / ".cache" / "binpick")


def digest(record: Mapping[str, object]) -> str:
    """16 hex digits of the sha-256 of ``record`` as sorted JSON (dataclasses and paths as text)."""
    return hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()[:16]


def part_identity(spec: str) -> str:
    """A built-in part's name, a mesh file's content hash (a renamed file is the same part), or a photo
    folder's content hash."""
    p = Path(spec)
    if p.suffix.lower() in (".stl", ".obj") and p.is_file():
        return "sha256:" + hashlib.sha256(p.read_bytes()).hexdigest()
    if p.is_dir():
        h = hashlib.sha256()
        for f in sorted(q for q in p.rglob("*") if q.is_file()):
            h.update(str(f.relative_to(p)).encode())
            h.update(_file_sha256(f).encode())
        return "sha256:" + h.hexdigest()
    return spec


def step_dir(scope: str, step: str, key_record: Mapping[str, object], root: Path | None = None) -> Path:
    """Where a step with this key lives."""
    record = {"binpick": __version__, "scope": scope, "step": step, **key_record}
    return Path(root or cache_root()) / scope / f"{step}-{digest(record)}"


def check_step(folder: Path, verify: Iterable[str] = ("**/*",)) -> str:
    """``"ok"``, ``"missing"`` (no manifest: never finished) or ``"corrupt: <why>"``; files matching a
    ``verify`` glob are hashed against the manifest (every listed file must exist)."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return "missing"
    try:
        files: dict[str, str] = json.loads(path.read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return "corrupt: the manifest is unreadable"
    patterns = tuple(verify)
    for rel, sha in files.items():
        f = Path(folder) / rel
        if not f.is_file():
            return f"corrupt: {rel} is missing"
        if any(Path(rel).match(p) or p == "**/*" for p in patterns) and _file_sha256(f) != sha:
            return f"corrupt: {rel} does not match its hash"
    return "ok"


def cached_step(scope: str, step: str, key_record: Mapping[str, object], build: Callable[[Path], None],
                say: Say = lambda _m: None, root: Path | None = None, verify: Iterable[str] = ("**/*",),
                what: str | None = None) -> Path:
    """The folder of a finished step: from the cache, or built now by ``build(folder)``.

    ``build`` may find the partial work of an interrupted run in the folder and should resume it. A
    corrupt step is deleted and rebuilt. The manifest (every file's sha-256, the key record) is written last.
    """
    folder = step_dir(scope, step, key_record, root)
    label = what or f"{scope} {step}"
    state = check_step(folder, verify)
    if state == "ok":
        say(f"{label}: found in the cache ({folder})")
        if _RECORDERS:
            built = json.loads((folder / MANIFEST).read_text()).get("build_s")
            _record(scope, step, folder, True, None if built is None else float(built))
        return folder
    if state.startswith("corrupt"):
        say(f"{label}: the cached copy is {state}; rebuilding it")
        shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    _DEPTH[0] += 1
    try:
        build(folder)
    finally:
        _DEPTH[0] -= 1
    build_s = time.perf_counter() - t0
    files = {str(f.relative_to(folder)): _file_sha256(f) for f in sorted(folder.rglob("*"))
             if f.is_file() and f.name != MANIFEST and not (f.name.startswith(".") and f.name.endswith(".tmp"))}
    write_json_atomic(folder / MANIFEST, {"scope": scope, "step": step, "binpick": __version__,
                                          "key": dict(key_record), "files": files, "finished": time.time(),
                                          "build_s": round(build_s, 3)})
    _record(scope, step, folder, False, build_s)
    return folder


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
