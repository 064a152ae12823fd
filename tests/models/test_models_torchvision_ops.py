"""The pure-PyTorch torchvision operators against loop references, and the one-import-path rule."""

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from binpick.models.torchvision_ops import (
    import_torchvision,
    install_ops,
    uses_stand_ins,
)

tv = import_torchvision()
nms, batched_nms, roi_align = tv.ops.nms, tv.ops.batched_nms, tv.ops.roi_align

SRC = Path(__file__).resolve().parents[2] / "src" / "binpick"


# ------------------------------------------------------------------------------- references


def ref_nms(boxes, scores, thr):
    """Greedy NMS on Python floats."""
    b = boxes.tolist()
    order = sorted(range(len(b)), key=lambda i: -scores[i].item())
    keep, dead = [], set()
    for i in order:
        if i in dead:
            continue
        keep.append(i)
        for j in order:
            if j == i or j in dead:
                continue
            inter = (max(0.0, min(b[i][2], b[j][2]) - max(b[i][0], b[j][0]))
                     * max(0.0, min(b[i][3], b[j][3]) - max(b[i][1], b[j][1])))
            ai = (b[i][2] - b[i][0]) * (b[i][3] - b[i][1])
            aj = (b[j][2] - b[j][0]) * (b[j][3] - b[j][1])
            if inter / (ai + aj - inter) > thr:
                dead.add(j)
    return keep


def _bilinear(fmap, y, x, h, w):
    """torchvision's C++ bilinear_interpolate (roi_align_kernel.cpp), transcribed."""
    if y < -1.0 or y > h or x < -1.0 or x > w:
        return 0.0
    y, x = max(y, 0.0), max(x, 0.0)
    yl, xl = int(y), int(x)
    if yl >= h - 1:
        yh = yl = h - 1
        y = float(yl)
    else:
        yh = yl + 1
    if xl >= w - 1:
        xh = xl = w - 1
        x = float(xl)
    else:
        xh = xl + 1
    ly, lx = y - yl, x - xl
    hy, hx = 1 - ly, 1 - lx
    return hy * hx * fmap[yl][xl] + hy * lx * fmap[yl][xh] + ly * hx * fmap[yh][xl] + ly * lx * fmap[yh][xh]


def ref_roi_align(inp, rois, scale, ph_n, pw_n, sr, aligned):
    """torchvision's C++ CPU roi_align forward, transcribed as float64 Python loops."""
    _, c_n, h, w = inp.shape
    data = inp.double().tolist()
    out = torch.zeros(rois.size(0), c_n, ph_n, pw_n, dtype=torch.float64)
    off = 0.5 if aligned else 0.0
    for k, r in enumerate(rois.double().tolist()):
        sw, sh, ew, eh = (r[1] * scale - off, r[2] * scale - off, r[3] * scale - off, r[4] * scale - off)
        rw, rh = ew - sw, eh - sh
        if not aligned:
            rw, rh = max(rw, 1.0), max(rh, 1.0)
        bh, bw = rh / ph_n, rw / pw_n
        gh = sr if sr > 0 else math.ceil(rh / ph_n)
        gw = sr if sr > 0 else math.ceil(rw / pw_n)
        count = max(gh * gw, 1)
        for c in range(c_n):
            fmap = data[int(r[0])][c]
            for ph in range(ph_n):
                for pw in range(pw_n):
                    v = 0.0
                    for iy in range(gh):
                        y = sh + ph * bh + (iy + 0.5) * bh / gh
                        for ix in range(gw):
                            v += _bilinear(fmap, y, sw + pw * bw + (ix + 0.5) * bw / gw, h, w)
                    out[k, c, ph, pw] = v / count
    return out


def rand_boxes(gen, n, size=100.0):
    xy = torch.rand(n, 2, generator=gen) * size
    return torch.cat([xy, xy + torch.rand(n, 2, generator=gen) * size * 0.3 + 1], 1)


def rand_rois(gen, k, n_images, h, w, scale):
    """Rois in image coordinates: some partly or wholly off the map, a sixth of them tiny."""
    x1 = torch.rand(k, generator=gen) * (w / scale) * 1.2 - 0.1 * w / scale
    y1 = torch.rand(k, generator=gen) * (h / scale) * 1.2 - 0.1 * h / scale
    rw = torch.rand(k, generator=gen) * (w / scale) * 0.8
    rh = torch.rand(k, generator=gen) * (h / scale) * 0.8
    rw[: k // 6] = 0.3
    b = torch.randint(0, n_images, (k,), generator=gen).double()
    return torch.stack([b, x1, y1, x1 + rw, y1 + rh], 1).double()


# ------------------------------------------------------------------------------------ tests


def test_stand_ins_are_active_and_torchvision_has_ops():
    # the pinned torchvision wheel is a CUDA build: on this CPU torch its _C cannot load
    assert uses_stand_ins()
    assert tv.extension._has_ops()
    assert install_ops() is True and import_torchvision() is tv  # idempotent


def test_nms_matches_the_reference():
    gen = torch.Generator().manual_seed(0)
    for n in (0, 1, 2, 17, 120, 700):  # 700: several of the kernel's 256-box blocks
        boxes, scores = rand_boxes(gen, n).double(), torch.rand(n, generator=gen).double()
        thr = float(torch.rand((), generator=gen) * 0.9 + 0.05)
        assert nms(boxes, scores, thr).tolist() == ref_nms(boxes, scores, thr)
    boxes = torch.tensor([[0.0, 0, 10, 10], [0, 0, 10, 10], [20, 20, 30, 30]])
    assert nms(boxes, torch.tensor([0.5, 0.5, 0.4]), 0.5).tolist() == [0, 2]  # ties keep the first


@pytest.mark.parametrize("n", [150, 1200])  # torchvision offsets the classes apart up to 1000 boxes, then loops
def test_batched_nms_keeps_classes_apart(n):
    gen = torch.Generator().manual_seed(1)
    boxes, scores = rand_boxes(gen, n), torch.rand(n, generator=gen)
    idxs = torch.randint(0, 3, (n,), generator=gen)
    want = []
    for c in range(3):
        members = (idxs == c).nonzero().flatten()
        want += members[ref_nms(boxes[members], scores[members], 0.5)].tolist()
    assert batched_nms(boxes, scores, idxs, 0.5).tolist() == sorted(want, key=lambda i: -scores[i].item())


@pytest.mark.parametrize("aligned", [False, True])
@pytest.mark.parametrize("sampling_ratio", [-1, 0, 2])
def test_roi_align_matches_the_cpp_kernel(aligned, sampling_ratio):
    gen = torch.Generator().manual_seed(2)
    for n, c, h, w in [(2, 2, 9, 13), (1, 1, 1, 7), (1, 2, 1, 1)]:
        x = torch.randn(n, c, h, w, generator=gen, dtype=torch.float64)
        for scale in (1.0, 0.25):
            rois = rand_rois(gen, 8, n, h, w, scale)
            want = ref_roi_align(x, rois, scale, 2, 3, sampling_ratio, aligned)
            got = roi_align(x, rois, (2, 3), scale, sampling_ratio, aligned)
            torch.testing.assert_close(got, want, atol=1e-9, rtol=0)
            got32 = roi_align(x.float(), rois.float(), (2, 3), scale, sampling_ratio, aligned)
            torch.testing.assert_close(got32.double(), want, atol=1e-4, rtol=0)


def test_roi_align_of_an_empty_roi_set():
    x = torch.randn(1, 3, 8, 8)
    assert roi_align(x, torch.zeros(0, 5), (7, 7), 1.0, 2, True).shape == (0, 3, 7, 7)


def test_roi_align_matches_torchvisions_python_version_inside_the_map():
    # torchvision's eager Python roi_align differs from the C++ kernel only near and past the map's far edge
    from torchvision.ops.roi_align import _roi_align as python_roi_align

    gen = torch.Generator().manual_seed(3)
    x = torch.randn(2, 3, 20, 24, generator=gen)
    rois = rand_rois(gen, 20, 2, 20, 24, 0.25).float()
    rois[:, 1:] = rois[:, 1:].clamp(min=0)
    rois[:, [1, 3]] = rois[:, [1, 3]].clamp(max=24 / 0.25 - 12)
    rois[:, [2, 4]] = rois[:, [2, 4]].clamp(max=20 / 0.25 - 12)
    rois[:, 3:] = torch.maximum(rois[:, 3:], rois[:, 1:3] + 4)
    for aligned in (False, True):
        want = python_roi_align.__wrapped__(x, rois, 0.25, 7, 7, 2, aligned)
        torch.testing.assert_close(roi_align(x, rois, (7, 7), 0.25, 2, aligned), want, atol=1e-5, rtol=0)


@pytest.mark.parametrize("aligned", [False, True])
@pytest.mark.parametrize("sampling_ratio", [-1, 2])
def test_roi_align_gradcheck(aligned, sampling_ratio):
    gen = torch.Generator().manual_seed(4)
    x = torch.randn(2, 2, 5, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    rois = rand_rois(gen, 4, 2, 5, 6, 0.5)
    assert torch.autograd.gradcheck(lambda t: roi_align(t, rois, (3, 2), 0.5, sampling_ratio, aligned), (x,))


def test_unsupported_ops_raise():
    x = torch.randn(1, 1, 4, 4)
    with pytest.raises(NotImplementedError, match="roi_pool"):
        tv.ops.roi_pool(x, torch.tensor([[0.0, 0, 0, 2, 2]]), (2, 2))


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120)


def test_a_failed_direct_import_does_not_break_the_stand_ins():
    code = ("try:\n    import torchvision\nexcept RuntimeError:\n    pass\nelse:\n    raise SystemExit('imported')\n"
            "from binpick.models.torchvision_ops import import_torchvision\n"
            "tv = import_torchvision()\nassert tv.extension._has_ops()\n"
            "import torch\nprint(tv.ops.nms(torch.tensor([[0., 0, 1, 1]]), torch.tensor([1.0]), 0.5).tolist())\n")
    r = _run(code)
    assert r.returncode == 0 and r.stdout.strip() == "[0]", r.stdout + r.stderr


def test_nothing_happens_where_the_real_ops_load():
    code = ("import sys\nimport binpick.models.torchvision_ops as ops\n"
            "ops._real_ops_loaded = lambda: True\n"
            "assert ops.install_ops() is False and not ops.uses_stand_ins()\n"
            "assert not any(m.split('.')[0] == 'torchvision' for m in sys.modules)\n")
    r = _run(code)
    assert r.returncode == 0, r.stdout + r.stderr


_IMPORT = re.compile(r"^\s*(?:import\s+torchvision\b|from\s+torchvision\b)", re.MULTILINE)


def test_only_torchvision_ops_imports_torchvision():
    # torchvision fails to import on this torch unless binpick.models.torchvision_ops supplies its operators
    offenders = [str(p.relative_to(SRC)) for p in sorted(SRC.rglob("*.py"))
                 if p.name != "torchvision_ops.py" and _IMPORT.search(p.read_text())]
    assert not offenders, f"import torchvision through binpick.models.torchvision_ops.import_torchvision(): {offenders}"
