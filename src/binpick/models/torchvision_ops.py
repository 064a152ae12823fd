"""torchvision on the project's CPU torch: pure-PyTorch stand-ins for its compiled operators.

Why this exists: the project pins ``torch==2.13.0`` (a CPU build) and
``torchvision==0.28.0``, the release built against it. PyPI's x86_64 torchvision
wheel is a CUDA build: its ``torchvision/_C.so`` links ``libcudart`` and
``libtorch_cuda.so``, which the CPU torch lacks, so the library does not load,
torchvision's import-time registrations then name operators that were never
defined, and ``import torchvision`` dies with ``RuntimeError: operator
torchvision::nms does not exist``.

:func:`import_torchvision` is the one way binpick imports torchvision (a test
checks that no other module does). It first tries the real ``_C`` library: where
it loads (a CPU build of torchvision, or CUDA torch), nothing here is used. Where
it does not, it defines the 15 ``torchvision::`` operators with the compiled
library's schemas and lets torchvision's loader believe ``_C`` loaded, so its
own autograd, autocast and fake-tensor registrations attach to them as usual.

* implemented (CPU and CUDA kernels): ``nms``, ``roi_align`` and
  ``_roi_align_backward``, all that Faster/Mask R-CNN (RPN, MultiScaleRoIAlign,
  box and mask heads, batched_nms) call;
* ``_cuda_version`` returns -1 (no CUDA);
* every other operator (``roi_pool``, ``ps_roi_align``, ``ps_roi_pool``,
  ``deform_conv2d``, the quantised ``qnms`` / ``qroi_align``,
  ``box_iou_rotated`` and their backwards) raises ``NotImplementedError``.

``roi_align`` follows torchvision's C++ kernel: ``aligned`` half-pixel offset,
the adaptive ``ceil(roi / bin)`` sampling grid for ``sampling_ratio <= 0``,
samples outside ``[-1, size]`` counting as 0 and samples inside it clamped to
the edge pixel. It is computed as one sparse matrix product: each (roi, bin)
row of the matrix holds the bilinear weights of the feature-map pixels its
samples read, so the forward pass is ``M @ X`` on the channels-last map and the
backward pass ``Mᵀ @ G`` (at 320×256, 1000 box-head rois take 8× less time than
gathering the samples with ``F.grid_sample``, the earlier form). In float64 it
equals a loop transcription of the C++ kernel to 1e-9; against the compiled ops
(with the earlier, equivalent form), a ResNet-18 Mask R-CNN step gave the same
losses to 6–7 digits and gradients within 1.2e-4 (relative).
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import math
import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

import torch

__all__ = ["IMPLEMENTED_OPS", "import_torchvision", "install_ops", "uses_stand_ins"]

# The schemas of torchvision 0.28's compiled library (csrc/ops/*.cpp), the ones its Python side calls.
_SCHEMAS: dict[str, str] = {
    "nms": "nms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor",
    "qnms": "qnms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor",
    "roi_align": "roi_align(Tensor input, Tensor rois, float spatial_scale, SymInt pooled_height, "
                 "SymInt pooled_width, int sampling_ratio, bool aligned) -> Tensor",
    "_roi_align_backward": "_roi_align_backward(Tensor grad, Tensor rois, float spatial_scale, "
                           "SymInt pooled_height, SymInt pooled_width, SymInt batch_size, SymInt channels, "
                           "SymInt height, SymInt width, int sampling_ratio, bool aligned) -> Tensor",
    "qroi_align": "qroi_align(Tensor input, Tensor rois, float input_scale, int input_zero_point, "
                  "float rois_scale, int rois_zero_point, float spatial_scale, SymInt pooled_height, "
                  "SymInt pooled_width, int sampling_ratio, bool aligned) -> Tensor",
    "roi_pool": "roi_pool(Tensor input, Tensor rois, float spatial_scale, SymInt pooled_height, "
                "SymInt pooled_width) -> (Tensor, Tensor)",
    "_roi_pool_backward": "_roi_pool_backward(Tensor grad, Tensor rois, Tensor argmax, float spatial_scale, "
                          "SymInt pooled_height, SymInt pooled_width, SymInt batch_size, SymInt channels, "
                          "SymInt height, SymInt width) -> Tensor",
    "ps_roi_align": "ps_roi_align(Tensor input, Tensor rois, float spatial_scale, SymInt pooled_height, "
                    "SymInt pooled_width, int sampling_ratio) -> (Tensor, Tensor)",
    "_ps_roi_align_backward": "_ps_roi_align_backward(Tensor grad, Tensor rois, Tensor channel_mapping, "
                              "float spatial_scale, SymInt pooled_height, SymInt pooled_width, "
                              "int sampling_ratio, SymInt batch_size, SymInt channels, SymInt height, "
                              "SymInt width) -> Tensor",
    "ps_roi_pool": "ps_roi_pool(Tensor input, Tensor rois, float spatial_scale, SymInt pooled_height, "
                   "SymInt pooled_width) -> (Tensor, Tensor)",
    "_ps_roi_pool_backward": "_ps_roi_pool_backward(Tensor grad, Tensor rois, Tensor channel_mapping, "
                             "float spatial_scale, SymInt pooled_height, SymInt pooled_width, "
                             "SymInt batch_size, SymInt channels, SymInt height, SymInt width) -> Tensor",
    "deform_conv2d": "deform_conv2d(Tensor input, Tensor weight, Tensor offset, Tensor mask, Tensor bias, "
                     "SymInt stride_h, SymInt stride_w, SymInt pad_h, SymInt pad_w, SymInt dilation_h, "
                     "SymInt dilation_w, SymInt groups, SymInt offset_groups, bool use_mask) -> Tensor",
    "_deform_conv2d_backward": "_deform_conv2d_backward(Tensor grad, Tensor input, Tensor weight, "
                               "Tensor offset, Tensor mask, Tensor bias, SymInt stride_h, SymInt stride_w, "
                               "SymInt pad_h, SymInt pad_w, SymInt dilation_h, SymInt dilation_w, "
                               "SymInt groups, SymInt offset_groups, bool use_mask) "
                               "-> (Tensor, Tensor, Tensor, Tensor, Tensor)",
    "box_iou_rotated": "box_iou_rotated(Tensor boxes1, Tensor boxes2) -> Tensor",
    "_cuda_version": "_cuda_version() -> int",
}

_CHUNK_ENTRIES = 1 << 22  # sampling-matrix entries built at once (about 100 MB with their indices)
_NMS_BLOCK = 256  # boxes checked together (128–512 are within 20 % of the best on 2,000 RPN boxes)

_library: torch.library.Library | None = None  # the stand-in definitions live as long as this object


# ------------------------------------------------------------------------------------------- nms


def _nms(dets: torch.Tensor, scores: torch.Tensor, iou_threshold: float) -> torch.Tensor:
    """Indices of the kept boxes by decreasing score: greedy NMS, a box whose IoU with a kept
    higher-scoring box exceeds the threshold is dropped (ties in score keep the lower index first).

    The boxes are taken in blocks of :data:`_NMS_BLOCK` in score order: a block is checked at once
    against every box kept before it, then greedily within itself. That is the same result as the
    one-by-one greedy pass, with IoUs computed against kept boxes only (2–3× faster than the full
    N × N matrix for the RPN's 1000–2000 proposals).
    """
    torch._check(dets.dim() == 2 and dets.size(1) == 4, lambda: f"boxes should be [N, 4], got {tuple(dets.shape)}")
    torch._check(scores.dim() == 1 and scores.size(0) == dets.size(0),
                 lambda: f"scores should be [N], got {tuple(scores.shape)} for {dets.size(0)} boxes")
    order = torch.sort(scores, descending=True, stable=True).indices
    boxes = dets.index_select(0, order)
    keep = torch.zeros(dets.size(0), dtype=torch.bool, device=dets.device)
    for s in range(0, boxes.size(0), _NMS_BLOCK):
        block = boxes[s:s + _NMS_BLOCK]
        kept_before = boxes[:s][keep[:s]]
        alive = ~_iou_above(block, kept_before, iou_threshold).any(1).cpu().numpy()
        within = _iou_above(block, block, iou_threshold).cpu().numpy()
        for i in range(block.size(0)):  # the greedy pass proper: sequential by nature
            if alive[i]:
                alive[i + 1:] &= ~within[i, i + 1:]
        keep[s:s + _NMS_BLOCK] = torch.from_numpy(alive).to(keep.device)
    return order[keep]


def _iou_above(a: torch.Tensor, b: torch.Tensor, iou_threshold: float) -> torch.Tensor:
    """``(len(a), len(b))`` bool: IoU of box a_i and box b_j > threshold (boxes x1 y1 x2 y2)."""
    w = (torch.minimum(a[:, None, 2], b[:, 2]) - torch.maximum(a[:, None, 0], b[:, 0])).clamp_(min=0)
    h = (torch.minimum(a[:, None, 3], b[:, 3]) - torch.maximum(a[:, None, 1], b[:, 1])).clamp_(min=0)
    inter = w * h
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / (area_a[:, None] + area_b - inter) > iou_threshold


# ------------------------------------------------------------------------------------- roi_align


def _axis_samples(start: torch.Tensor, bin_size: torch.Tensor, n_samples: torch.Tensor, n_bins: int,
                  max_samples: int, size: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample positions along one axis in pixels, and whether each counts.

    Returns ``(pos_px, valid)``, both ``(K, n_bins, max_samples)``. A roi with fewer than ``max_samples``
    samples per bin has its extra ones invalid. The C++ kernel reads 0 for a sample outside
    ``[-1, size]`` and clamps the others to ``[0, size - 1]``; positions are clamped here the same
    way, and invalid samples get weight 0 (their position is 0).
    """
    dt = start.dtype
    p = torch.arange(n_bins, device=start.device, dtype=dt)[None, :, None]
    i = torch.arange(max_samples, device=start.device, dtype=dt)[None, None, :]
    step = bin_size[:, None, None]
    pos = start[:, None, None] + p * step + (i + 0.5) * step / n_samples.clamp(min=1).to(dt)[:, None, None]
    valid = (i < n_samples[:, None, None].to(dt)) & (pos >= -1.0) & (pos <= size)  # NaN positions: invalid
    return torch.where(valid, pos.clamp(0, size - 1), torch.zeros_like(pos)), valid


def _axis_taps(pos_px: torch.Tensor, size: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The two pixels a bilinear sample at ``pos_px`` (in ``[0, size - 1]``) reads along one axis and the
    far one's weight: ``(low, high, frac)``; at the last pixel both are that pixel (the C++ kernel's rule)."""
    low = pos_px.floor().clamp(0, size - 1)
    frac = pos_px - low
    low_i = low.long()
    return low_i, (low_i + 1).clamp(max=size - 1), frac


def _sampling_matrix(rois: torch.Tensor, spatial_scale: float, batch_size: int, height: int, width: int,
                     pooled_height: int, pooled_width: int, sampling_ratio: int, aligned: bool,
                     dtype: torch.dtype) -> torch.Tensor:
    """roi_align as a sparse matrix: ``(K·PH·PW, N·H·W)`` CSR, row ``(roi, bin)`` holding the weights of the
    feature-map pixels (image-major, row-major) whose weighted sum is that bin.

    Each bin averages its roi's samples (``ceil(roi / bin)`` per axis for ``sampling_ratio <= 0``,
    else ``sampling_ratio``), each sample the bilinear mix of its 4 neighbouring pixels, so a row
    has ``4 · S`` entries, ``S`` the largest per-bin sample count (unused ones weigh 0). The forward
    pass is ``M @ X`` with ``X`` the ``(N·H·W, C)`` channels-last map, the backward ``Mᵀ @ G``.
    """
    rois = rois.to(dtype)
    offset = 0.5 if aligned else 0.0
    x1, y1, x2, y2 = (rois[:, k] * spatial_scale - offset for k in range(1, 5))
    roi_w, roi_h = x2 - x1, y2 - y1
    if not aligned:  # the legacy behaviour: rois are at least 1×1
        roi_w, roi_h = roi_w.clamp(min=1.0), roi_h.clamp(min=1.0)
    bin_h, bin_w = roi_h / pooled_height, roi_w / pooled_width
    if sampling_ratio > 0:
        n_y = torch.full_like(roi_h, sampling_ratio, dtype=torch.long)
        n_x = torch.full_like(roi_w, sampling_ratio, dtype=torch.long)
    else:
        n_y, n_x = torch.ceil(bin_h).long().clamp(min=0), torch.ceil(bin_w).long().clamp(min=0)
    max_y, max_x = max(int(n_y.max()), 1), max(int(n_x.max()), 1)
    py, ok_y = _axis_samples(y1, bin_h, n_y, pooled_height, max_y, height)  # (K, PH, Sy)
    px, ok_x = _axis_samples(x1, bin_w, n_x, pooled_width, max_x, width)  # (K, PW, Sx)
    y0, y1_, fy = _axis_taps(py, height)
    x0, x1_, fx = _axis_taps(px, width)
    k = rois.size(0)
    shape = (k, pooled_height, pooled_width, max_y, max_x)

    def by_y(t: torch.Tensor) -> torch.Tensor:
        return t[:, :, None, :, None].expand(shape)

    def by_x(t: torch.Tensor) -> torch.Tensor:
        return t[:, None, :, None, :].expand(shape)

    base = (rois[:, 0].long() * (height * width))[:, None, None, None, None]
    rows_low, rows_high = base + by_y(y0) * width, base + by_y(y1_) * width
    cols = torch.stack((rows_low + by_x(x0), rows_low + by_x(x1_), rows_high + by_x(x0), rows_high + by_x(x1_)), -1)
    wy, wx = by_y(fy), by_x(fx)
    count = (n_y * n_x).clamp(min=1).to(dtype)[:, None, None, None, None]
    weight = (by_y(ok_y) & by_x(ok_x)).to(dtype) / count
    vals = torch.stack(((1 - wy) * (1 - wx), (1 - wy) * wx, wy * (1 - wx), wy * wx), -1) * weight[..., None]
    n_rows, per_row = k * pooled_height * pooled_width, 4 * max_y * max_x
    crow = torch.arange(0, n_rows * per_row + 1, per_row, device=rois.device)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta state")
        return torch.sparse_csr_tensor(crow, cols.reshape(-1), vals.reshape(-1),
                                       size=(n_rows, batch_size * height * width), check_invariants=False)


def _roi_chunks(n_rois: int, entries_per_roi: int) -> Iterator[slice]:
    """Consecutive roi ranges, few enough rois to bound one sampling matrix."""
    per_call = max(1, _CHUNK_ENTRIES // max(entries_per_roi, 1))
    for s in range(0, n_rois, per_call):
        yield slice(s, min(s + per_call, n_rois))


def _entries_per_roi(rois: torch.Tensor, spatial_scale: float, ph: int, pw: int, sampling_ratio: int) -> int:
    """An upper bound on one roi's sampling-matrix entries: 4 per sample, ``ph · pw`` bins."""
    if sampling_ratio > 0 or rois.numel() == 0:
        return 4 * ph * pw * max(sampling_ratio, 1) ** 2
    side = float(torch.nan_to_num((rois[:, 3:5] - rois[:, 1:3]).abs(), nan=0.0, posinf=0.0).max()) * spatial_scale
    return 4 * ph * pw * (math.ceil(side / ph) + 1) * (math.ceil(side / pw) + 1)


def _as_float(t: torch.Tensor) -> torch.Tensor:
    # the kernels accumulate in float32 at least, as the C++ kernel does for half inputs
    return t.float() if t.dtype in (torch.float16, torch.bfloat16) else t


def _roi_align(input: torch.Tensor, rois: torch.Tensor, spatial_scale: float, pooled_height: int,
               pooled_width: int, sampling_ratio: int, aligned: bool) -> torch.Tensor:
    torch._check(rois.dim() == 2 and rois.size(1) == 5, lambda: "rois must have shape as Tensor[K, 5]")
    x = _as_float(input)
    n, c, h, w = x.shape
    ph, pw = int(pooled_height), int(pooled_width)
    out = x.new_zeros((rois.size(0), c, ph, pw))
    if out.numel() == 0 or h * w == 0:
        return out.to(input.dtype)
    x_cl = x.permute(0, 2, 3, 1).reshape(n * h * w, c)
    for sel in _roi_chunks(rois.size(0), _entries_per_roi(rois, spatial_scale, ph, pw, sampling_ratio)):
        m = _sampling_matrix(rois[sel], spatial_scale, n, h, w, ph, pw, sampling_ratio, aligned, x.dtype)
        out[sel] = torch.sparse.mm(m, x_cl).reshape(-1, ph, pw, c).permute(0, 3, 1, 2)
    return out.to(input.dtype)


def _roi_align_backward(grad: torch.Tensor, rois: torch.Tensor, spatial_scale: float, pooled_height: int,
                        pooled_width: int, batch_size: int, channels: int, height: int, width: int,
                        sampling_ratio: int, aligned: bool) -> torch.Tensor:
    g = _as_float(grad)
    n, c, h, w = int(batch_size), int(channels), int(height), int(width)
    ph, pw = int(pooled_height), int(pooled_width)
    grad_cl = g.new_zeros((n * h * w, c))
    if g.numel() == 0 or rois.size(0) == 0 or h * w == 0:
        return g.new_zeros((n, c, h, w)).to(grad.dtype)
    for sel in _roi_chunks(rois.size(0), _entries_per_roi(rois, spatial_scale, ph, pw, sampling_ratio)):
        m = _sampling_matrix(rois[sel], spatial_scale, n, h, w, ph, pw, sampling_ratio, aligned, g.dtype)
        grad_cl += torch.sparse.mm(m.t(), g[sel].permute(0, 2, 3, 1).reshape(-1, c))
    return grad_cl.reshape(n, h, w, c).permute(0, 3, 1, 2).contiguous().to(grad.dtype)


# ------------------------------------------------------------------------------------------ install

IMPLEMENTED_OPS: dict[str, Callable[..., torch.Tensor]] = {
    "nms": _nms, "roi_align": _roi_align, "_roi_align_backward": _roi_align_backward}


def _not_implemented(name: str) -> Callable[..., torch.Tensor]:
    def kernel(*_args: object, **_kwargs: object) -> torch.Tensor:
        raise NotImplementedError(f"torchvision::{name} has no stand-in in binpick.models.torchvision_ops "
                                  f"(only {', '.join(IMPLEMENTED_OPS)}): it needs torchvision's compiled ops")

    return kernel


def _define_ops() -> torch.library.Library:
    lib = torch.library.Library("torchvision", "DEF")
    for name, schema in _SCHEMAS.items():
        lib.define(schema)
        if name == "_cuda_version":
            lib.impl(name, lambda: -1, "CompositeExplicitAutograd")
            continue
        kernel = IMPLEMENTED_OPS.get(name) or _not_implemented(name)
        for key in ("CPU", "CUDA"):  # as the compiled library; autograd comes from torchvision's registrations
            lib.impl(name, kernel, key)
    return lib


def _real_ops_loaded() -> bool:
    return hasattr(torch.ops.torchvision, "nms")


def _extension_path() -> Path:
    """torchvision's ``_C`` library, found without importing torchvision (as its own loader finds it)."""
    spec = importlib.util.find_spec("torchvision")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("torchvision is not installed: run `make install` (requirements.lock pins "
                          "torchvision==0.28.0)")
    folder = next(iter(spec.submodule_search_locations))
    loader = (importlib.machinery.ExtensionFileLoader, importlib.machinery.EXTENSION_SUFFIXES)
    ext = importlib.machinery.FileFinder(folder, loader).find_spec("_C")
    if ext is None or ext.origin is None:
        raise ImportError(f"torchvision in {folder} has no _C extension: reinstall torchvision==0.28.0")
    return Path(ext.origin)


def _load_real_library(path: Path) -> bool:
    try:
        torch.ops.load_library(str(path))
    except OSError:  # the CUDA-linked build on a CPU torch
        return False
    return _real_ops_loaded()


def _forget_failed_import() -> None:
    # A failed `import torchvision` removes the package from sys.modules but keeps the submodules it had
    # finished, among them torchvision.extension with its "no ops" verdict: drop them so the next import
    # starts over.
    for name in [m for m in sys.modules if m.startswith("torchvision.")]:
        del sys.modules[name]


@contextmanager
def _extension_load_succeeds(path: Path) -> Iterator[None]:
    """While torchvision imports, its ``torch.ops.load_library(_C)`` succeeds without loading anything.

    torchvision.extension decides ``_has_ops()`` from whether that call raises, and registers
    autograd, autocast and meta kernels for its operators only when it did not.
    """
    real = torch.ops.load_library

    def load_library(p: str) -> None:
        if Path(p) != path:
            real(p)

    torch.ops.load_library = load_library
    try:
        yield
    finally:
        torch.ops.load_library = real


def install_ops() -> bool:
    """Make ``import torchvision`` work on this torch; True when the stand-ins are in use.

    Idempotent. A no-op (False) when torchvision's real compiled operators load.

    Raises:
        ImportError: torchvision is not installed.
        RuntimeError: torchvision was imported without its operators before this ran.
    """
    global _library
    if _library is not None:
        return True
    if _real_ops_loaded():
        return False
    if "torchvision" in sys.modules:
        raise RuntimeError("torchvision was imported before binpick.models.torchvision_ops could supply its "
                           "operators: import it with binpick.models.torchvision_ops.import_torchvision()")
    _forget_failed_import()
    path = _extension_path()
    if _load_real_library(path):
        return False
    lib = _define_ops()
    try:
        with _extension_load_succeeds(path):
            importlib.import_module("torchvision")
    except BaseException:
        _forget_failed_import()
        sys.modules.pop("torchvision", None)
        lib._destroy()  # undefine the operators, so that a later attempt can define them again
        raise
    _library = lib
    return True


def uses_stand_ins() -> bool:
    """Whether torchvision runs on the operators of this module (False: its compiled ones, or not loaded yet)."""
    return _library is not None


def import_torchvision() -> ModuleType:
    """The ``torchvision`` module, with working operators (installs the stand-ins first where needed)."""
    install_ops()
    return importlib.import_module("torchvision")
