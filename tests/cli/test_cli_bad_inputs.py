"""Bad inputs, generated with Hypothesis: every file binpick reads, mangled (truncated, bytes flipped,
garbage, empty, wrong shapes and channels, oversized headers), gets a one-line ``error:`` (the last line on
stderr, after any progress) and exit code 2
(or, where the mangled file still reads, a normal run), never a traceback, and leaves no half-written
output. A corrupt file inside a folder is skipped and counted instead.

Commands are run in this process (typer's runner); each case gets fresh output paths. The number of
cases is the sum of ``max_examples`` below (:data:`CASES`)."""

import importlib.util
import json
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from binpick.cell.camera_files import write_intrinsics, write_pose
from binpick.cli.main import app
from binpick.errors import BinpickError
from binpick.geometry.camera import CameraIntrinsics

EXAMPLES = {"image": 70, "depth": 50, "camera": 50, "pose": 40, "mesh": 50, "model": 50, "dataset": 50,
            "annotations": 70, "cell_file": 40, "set": 50}
CASES = sum(EXAMPLES.values())
W, H = 64, 48


def cases(kind: str):
    return settings(max_examples=EXAMPLES[kind], deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large])


def mangled(base: bytes) -> st.SearchStrategy[bytes]:
    """Truncations, byte flips, garbage and the empty file."""
    n = max(1, len(base))
    flips = st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, 255)), min_size=1, max_size=6)

    def flip(edits):
        b = bytearray(base)
        for i, v in edits:
            if i < len(b):
                b[i] = v
        return bytes(b)

    return st.one_of(st.integers(0, n - 1).map(lambda k: base[:k]), flips.map(flip), st.binary(max_size=512),
                     st.just(b""))


def png_header_claiming(w: int, h: int) -> bytes:
    """A PNG whose header says ``w`` x ``h`` (its data is one row: decoding it all would be the cost)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * (1 + 3 * w)))
            + chunk(b"IEND", b""))


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    """One valid file of every kind, and a trained (tiny) U-Net with its dataset."""
    root = tmp_path_factory.mktemp("valid")
    rgb = np.full((H, W, 3), 80, np.uint8)
    rgb[10:30, 20:44] = (200, 160, 60)
    depth = np.full((H, W), 0.9, np.float32)
    depth[10:30, 20:44] = 0.85
    cv2.imwrite(str(root / "a.color.png"), rgb)
    cv2.imwrite(str(root / "a.color.jpg"), rgb)
    np.save(root / "a.depth.npy", depth)
    cv2.imwrite(str(root / "a16.depth.png"), (depth * 1000).astype(np.uint16))
    write_intrinsics(root / "cam.yaml", CameraIntrinsics(W, H, 60.0, 60.0, 31.5, 23.5))
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 1.0]
    write_pose(root / "pose.yaml", "T_base_camera", T)
    # a mesh: a 4 cm cube as ASCII STL
    import trimesh

    trimesh.creation.box((0.04, 0.04, 0.04)).export(root / "cube.stl")
    # LabelMe photos → dataset → a U-Net trained for one epoch
    spec = importlib.util.spec_from_file_location("cli_eval", Path(__file__).with_name("test_cli_eval.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod._photos(root / "photos", np.random.default_rng(0))
    run = CliRunner()
    r = run.invoke(app, ["bins", "import", "--images", str(root / "photos"), "--annotations", str(root / "photos"),
                         "--out", str(root / "bins"), "--classes", "cube,prism"])
    assert r.exit_code == 0, r.output
    r = run.invoke(app, ["train", "unet", "--data", str(root / "bins"), "--out", str(root / "model"), "--no-progress",
                         "--set", "epochs=1", "--set", "input_size=64,48", "--set", "batch_size=6",
                         "--set", "val_fraction=0.2", "--set", "threads=1"])
    assert r.exit_code == 0, r.output
    return root


def invoke(args: list[str], out_paths: list[Path]):
    """Run the command; assert the contract; returns the result."""
    r = CliRunner().invoke(app, [str(a) for a in args])
    assert r.exception is None or isinstance(r.exception, SystemExit), (
        f"{args}: raised {type(r.exception).__name__}: {r.exception}")
    assert "Traceback" not in r.output, r.output
    assert r.exit_code in (0, 2), f"{args}: exit {r.exit_code}: {r.output[-500:]}"
    if r.exit_code == 2:
        errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]  # progress lines may precede it
        assert len(errors) == 1 and r.stderr.rstrip().splitlines()[-1] == errors[0], f"{args}: {r.stderr!r}"
        for p in out_paths:  # nothing half-written
            assert not p.exists() or (p.is_dir() and not any(p.iterdir())), f"{p} was written by a failed run"
    for p in out_paths:  # no temporary files left anywhere beside the outputs
        parent = p.parent
        assert not [q for q in parent.iterdir() if q.name.startswith(".") and q.name.endswith(".tmp")], \
            f"temporary files left in {parent}"
    return r


def fresh(tmp_path_factory, name="case") -> Path:
    return tmp_path_factory.mktemp(name)


def detect_args(valid, rgb, depth=None, camera=None, pose=None, extra=()):
    return ["detect", "--recipe", "binpick", "--rgb", rgb, "--camera", camera or valid / "cam.yaml",
            *(["--depth", depth] if depth else []), *(["--pose", pose] if pose else []), *extra]


@cases("image")
@given(st.data())
def test_mangled_images(valid, tmp_path_factory, data):
    base = data.draw(st.sampled_from(["a.color.png", "a.color.jpg"]))
    kind = data.draw(st.sampled_from(["mangled", "mangled", "mangled", "shape", "huge"]))
    case = fresh(tmp_path_factory)
    f = case / base
    if kind == "mangled":
        f.write_bytes(data.draw(mangled((valid / base).read_bytes())))
    elif kind == "shape":
        h, w = data.draw(st.integers(1, 3)), data.draw(st.integers(1, 80))
        ch = data.draw(st.sampled_from([1, 2, 4]))
        img = np.zeros((h, w, ch) if ch != 1 else (h, w), np.uint8)
        f = f.with_suffix(".png")
        if not cv2.imwrite(str(f), img[..., :1] if ch == 2 else img):
            f.write_bytes(b"")
    else:
        f = case / "huge.png"
        f.write_bytes(png_header_claiming(20000, data.draw(st.sampled_from([20000, 15000, 30000]))))
    out = case / "out.json"
    invoke(detect_args(valid, f, valid / "a.depth.npy", extra=["--json", out]), [out])


def test_a_corrupt_image_in_a_folder_is_skipped_and_counted(valid, tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for name in ("a", "b"):
        (folder / f"{name}.color.png").write_bytes((valid / "a.color.png").read_bytes())
        np.save(folder / f"{name}.depth.npy", np.load(valid / "a.depth.npy"))
    (folder / "b.color.png").write_bytes((valid / "a.color.png").read_bytes()[:60])
    out = tmp_path / "out.json"
    r = invoke(detect_args(valid, folder, folder, extra=["--json", out]), [out])
    assert r.exit_code == 0
    doc = json.loads(out.read_text())
    assert doc["counts"]["images"] == 1 and doc["counts"]["skipped"] == 1
    assert "b.color.png" in doc["skipped"][0]["file"]


@cases("depth")
@given(st.data())
def test_mangled_depth(valid, tmp_path_factory, data):
    base = data.draw(st.sampled_from(["a.depth.npy", "a16.depth.png"]))
    case = fresh(tmp_path_factory)
    f = case / base
    if data.draw(st.booleans()):
        f.write_bytes(data.draw(mangled((valid / base).read_bytes())))
    else:  # valid files of the wrong shape or type
        shape = data.draw(st.sampled_from([(0, 0), (3,), (W, H), (H, W, 3), (1, 1), (H * 2, W * 3)]))
        arr = np.ones(shape, data.draw(st.sampled_from([np.float32, np.float64, np.int8, np.bool_])))
        f = case / "a.depth.npy"
        np.save(f, arr)
    out = case / "out.json"
    invoke(detect_args(valid, valid / "a.color.png", f, extra=["--json", out, "--depth-scale", "0.001"]), [out])


@cases("camera")
@given(st.data())
def test_mangled_camera_files(valid, tmp_path_factory, data):
    case = fresh(tmp_path_factory)
    f = case / "cam.yaml"
    text = (valid / "cam.yaml").read_text()
    if data.draw(st.booleans()):
        f.write_bytes(data.draw(mangled(text.encode())))
    else:  # well-formed YAML with wrong values
        key = data.draw(st.sampled_from(["image_width", "image_height", "camera_matrix", "distortion_coefficients"]))
        value = data.draw(st.sampled_from(["-5", "0", "nan", "1e308", "[1, 2]", "abc"]))
        lines = [ln for ln in text.splitlines() if not ln.startswith(key)]
        f.write_text("\n".join(lines) + (f"\n{key}: {value}\n" if key.startswith("image") else "\n"))
    out = case / "out.json"
    invoke(detect_args(valid, valid / "a.color.png", valid / "a.depth.npy", camera=f, extra=["--json", out]), [out])


@cases("pose")
@given(st.data())
def test_mangled_pose_files(valid, tmp_path_factory, data):
    case = fresh(tmp_path_factory)
    f = case / "pose.yaml"
    if data.draw(st.booleans()):
        f.write_bytes(data.draw(mangled((valid / "pose.yaml").read_bytes())))
    else:
        m = data.draw(st.sampled_from([np.zeros((4, 4)), np.full((4, 4), np.nan), np.eye(3), np.eye(4) * 2,
                                       np.ones((2, 8))]))
        f = case / "pose.txt"
        np.savetxt(f, m)
    out = case / "out.json"
    invoke(detect_args(valid, valid / "a.color.png", valid / "a.depth.npy", pose=f, extra=["--json", out]), [out])


@cases("mesh")
@given(st.data())
def test_mangled_meshes_fail_with_one_error_type(valid, tmp_path_factory, data):
    """A mesh is read when a part type is loaded (before any simulation): only BinpickError may escape,
    with a one-line message."""
    from binpick.cell.sim.parts import load_mesh_part

    case = fresh(tmp_path_factory)
    suffix = data.draw(st.sampled_from([".stl", ".obj", ".ply"]))
    f = case / f"part{suffix}"
    f.write_bytes(data.draw(mangled((valid / "cube.stl").read_bytes())))
    try:
        load_mesh_part(f, cache_dir=case / "convex")
    except BinpickError as e:
        assert "\n" not in str(e) and str(f.name) in str(e)


@cases("model")
@given(st.data())
def test_mangled_model_folders(valid, tmp_path_factory, data):
    import shutil

    case = fresh(tmp_path_factory)
    model = case / "model"
    shutil.copytree(valid / "model", model)
    target = data.draw(st.sampled_from(["model.safetensors", "model.json", "train_config.json", "delete", "kind"]))
    if target == "delete":
        (model / data.draw(st.sampled_from(sorted(p.name for p in model.iterdir())))).unlink()
    elif target == "kind":
        info = json.loads((model / "model.json").read_text())
        info[data.draw(st.sampled_from(sorted(info)))] = data.draw(st.sampled_from(["cfn", 3, None, [1], "x"]))
        (model / "model.json").write_text(json.dumps(info))
    elif (model / target).is_file():
        (model / target).write_bytes(data.draw(mangled((model / target).read_bytes())))
    out = case / "eval.json"
    invoke(["eval", "segmentation", "--model", model, "--data", valid / "bins", "--json", out, "--no-progress",
            "--set", "threads=1"], [out])


@cases("dataset")
@given(st.data())
def test_mangled_dataset_folders(valid, tmp_path_factory, data):
    import shutil

    case = fresh(tmp_path_factory)
    bins = case / "bins"
    shutil.copytree(valid / "bins", bins)
    files = sorted(str(p.relative_to(bins)) for p in bins.rglob("*") if p.is_file())
    target = data.draw(st.sampled_from(files))
    if data.draw(st.integers(0, 4)) == 0:
        (bins / target).unlink()
    else:
        (bins / target).write_bytes(data.draw(mangled((bins / target).read_bytes())))
    out = case / "eval.json"
    invoke(["eval", "segmentation", "--model", valid / "model", "--data", bins, "--json", out, "--no-progress",
            "--set", "threads=1"], [out])


json_values = st.recursive(st.none() | st.booleans() | st.integers(-5, 10**6) | st.floats(allow_nan=True, allow_subnormal=False) |
                           st.text(max_size=8), lambda kids: st.lists(kids, max_size=4) |
                           st.dictionaries(st.text(max_size=8), kids, max_size=4), max_leaves=12)


@cases("annotations")
@given(st.data())
def test_mangled_coco_and_labelme(valid, tmp_path_factory, data):
    import shutil

    case = fresh(tmp_path_factory)
    photos = case / "photos"
    shutil.copytree(valid / "photos", photos)
    labelme = data.draw(st.booleans())
    if labelme:
        target = photos / data.draw(st.sampled_from(sorted(p.name for p in photos.glob("*.json"))))
        ann = photos
    else:
        doc = {"images": [], "annotations": [], "categories": [{"id": 1, "name": "cube"}, {"id": 2, "name": "prism"}]}
        for i, j in enumerate(sorted(photos.glob("*.json"))):
            lm = json.loads(j.read_text())
            doc["images"].append({"id": i + 1, "file_name": lm["imagePath"], "width": lm["imageWidth"],
                                  "height": lm["imageHeight"]})
            for s in lm["shapes"]:
                doc["annotations"].append({"id": len(doc["annotations"]) + 1, "image_id": i + 1,
                                           "category_id": 1 if s["label"] == "cube" else 2,
                                           "segmentation": [sum(s["points"], [])], "iscrowd": 0})
            j.unlink()
        target = case / "coco.json"
        target.write_text(json.dumps(doc))
        ann = target
    how = data.draw(st.sampled_from(["bytes", "bytes", "structure", "field"]))
    if how == "bytes":
        target.write_bytes(data.draw(mangled(target.read_bytes())))
    elif how == "structure":
        target.write_text(json.dumps(data.draw(json_values)))
    else:
        doc = json.loads(target.read_text())
        key = data.draw(st.sampled_from(sorted(doc)))
        doc[key] = data.draw(json_values)
        target.write_text(json.dumps(doc))
    out = case / "dataset"
    invoke(["bins", "import", "--images", photos, "--annotations", ann, "--out", out, "--classes", "cube,prism"],
           [out])


@cases("cell_file")
@given(st.data())
def test_mangled_cell_files(valid, tmp_path_factory, data):
    case = fresh(tmp_path_factory)
    f = case / "cell.yaml"
    base = ("cameras:\n  overhead: {driver: folder, path: frames, intrinsics: cam.yaml, pose: pose.yaml, "
            "mount: fixed}\nrobot: {driver: ur, host: 192.0.2.1, workspace: {lo_m: [0, -0.5, 0], hi_m: [1, 0.5, 1]}}\n"
            "tool: {kind: suction, cup_radius_m: 0.015}\n"
            "bin: {center_xy_m: [0.5, 0.0], inner_size_m: [0.3, 0.2], floor_z_m: 0.02, rim_z_m: 0.12}\n"
            "tray: {center_xy_m: [0.2, 0.4], inner_size_m: [0.2, 0.1], floor_z_m: 0.01, rim_z_m: 0.06}\n")
    f.write_bytes(data.draw(mangled(base.encode())))
    out = case / "check.json"
    invoke(["cell", "check", "--cell", f, "--dry-run", "--no-motion", "--json", out], [out])


@cases("set")
@given(st.data())
def test_bad_set_values(valid, tmp_path_factory, data):
    from binpick.recipes.binpick import BinpickConfig
    import dataclasses

    keys = [f.name for f in dataclasses.fields(BinpickConfig)]
    key = data.draw(st.sampled_from(keys + ["seal.cup_radius_m", "segments.min_area_px", "nope", "seal.nope", ""]))
    value = data.draw(st.sampled_from(["", "nan", "-1", "1e999", "abc", "[1,2", "None", "0", "true", "{}"]) |
                      st.text(max_size=6))
    case = fresh(tmp_path_factory)
    out = case / "out.json"
    invoke(detect_args(valid, valid / "a.color.png", valid / "a.depth.npy",
                       extra=["--json", out, "--set", f"{key}={value}" if data.draw(st.booleans()) else key]), [out])


def test_the_number_of_cases():
    assert CASES >= 500
