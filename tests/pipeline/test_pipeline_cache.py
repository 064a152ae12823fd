"""The onboarding cache: one layout, keyed steps, a manifest with hashes written last, corrupt steps rebuilt."""

import json

from binpick.pipeline.cache import (
    MANIFEST,
    cached_step,
    check_step,
    part_identity,
    step_dir,
)


def _build(calls):
    def build(folder):
        calls.append(folder)
        (folder / "model").mkdir(exist_ok=True)
        (folder / "model" / "weights.bin").write_bytes(b"\x01\x02" * 100)
        (folder / "notes.txt").write_text("made")
    return build


def test_a_step_is_built_once_and_found_after(tmp_path):
    calls = []
    a = cached_step("recipe", "model", {"x": 1}, _build(calls), root=tmp_path)
    b = cached_step("recipe", "model", {"x": 1}, _build(calls), root=tmp_path)
    assert a == b and len(calls) == 1 and a.parent == tmp_path / "recipe" and a.name.startswith("model-")
    manifest = json.loads((a / MANIFEST).read_text())
    assert set(manifest["files"]) == {"model/weights.bin", "notes.txt"} and manifest["key"] == {"x": 1}
    c = cached_step("recipe", "model", {"x": 2}, _build(calls), root=tmp_path)
    assert c != a and len(calls) == 2


def test_an_unfinished_step_resumes_and_a_corrupt_one_is_rebuilt(tmp_path):
    folder = step_dir("recipe", "model", {"x": 1}, tmp_path)
    folder.mkdir(parents=True)
    (folder / "partial.txt").write_text("half")
    assert check_step(folder) == "missing"
    calls = []
    cached_step("recipe", "model", {"x": 1}, _build(calls), root=tmp_path)
    assert (folder / "partial.txt").is_file() and calls == [folder]  # resumed in place
    (folder / "model" / "weights.bin").write_bytes(b"\x01")  # truncated
    assert check_step(folder).startswith("corrupt: model/weights.bin")
    said = []
    cached_step("recipe", "model", {"x": 1}, _build(calls), say=said.append, root=tmp_path)
    assert len(calls) == 2 and any("rebuilding" in m for m in said) and check_step(folder) == "ok"
    assert not (folder / "partial.txt").exists()  # the corrupt step was removed before the rebuild
    (folder / "notes.txt").write_text("edited")
    assert check_step(folder, verify=("model/*",)) == "ok"  # only the verified files are hashed


def test_parts_are_identified_by_content(tmp_path):
    a, b = tmp_path / "a.stl", tmp_path / "b.stl"
    a.write_bytes(b"solid x")
    b.write_bytes(b"solid x")
    assert part_identity(str(a)) == part_identity(str(b)) != part_identity("cuboid") == "cuboid"
    photos = tmp_path / "photos"
    photos.mkdir()
    (photos / "p.png").write_bytes(b"1")
    first = part_identity(str(photos))
    (photos / "p.png").write_bytes(b"2")
    assert part_identity(str(photos)) != first
