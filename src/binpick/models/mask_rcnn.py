"""Instance segmentation: torchvision's Mask R-CNN on a small backbone trained from scratch (seed 003 §III-A).

The paper's network is Mask R-CNN: a backbone with a Feature Pyramid Network,
a Region Proposal Network, RoIAlign instead of RoIPool, and a box branch
(class + box regression, Fast R-CNN losses) in parallel with an FCN mask
branch (a per-class ``M × M`` binary mask, sigmoid cross-entropy on the RoI's
class only); positives and negatives are sampled 1:3 in training and 1000
RoIs are proposed per image at inference. All of that is torchvision's
:class:`~torchvision.models.detection.MaskRCNN`, used here as it is
(``box_positive_fraction=0.25``, ``rpn_post_nms_top_n_test=1000``).

What differs is the backbone: the paper's ResNet-101 was pre-trained and then
trained on COCO; here no weights are ever downloaded (every torchvision builder
is called with ``weights=None``) and the network trains on the cell's bin
captures on a CPU, so the default ``"tiny"`` backbone is four stride-2 stages
of two 3×3 convolutions with BatchNorm (C2–C5 at strides 4–32), feeding
torchvision's :class:`~torchvision.ops.FeaturePyramidNetwork` through
:class:`~torchvision.models.detection.backbone_utils.BackboneWithFPN` (P2–P5
plus a max-pooled P6). ``"resnet18"`` is torchvision's ResNet-18 (trainable
BatchNorm, from scratch) under the same FPN. The heads are narrowed to match
(``box_head_dim``, ``mask_head_channels``), and the anchors are sized for the
cell's parts at the working resolution: at 320×256 a bin crop shows them as
boxes of about 20–55 px, covered by the 16–96 px anchors of P2–P4.

Inputs and outputs are torchvision's: in training ``model(images, targets)``
with ``images`` a list of ``(3, H, W)`` float tensors in [0, 1] and targets
``{"boxes": (N, 4) x1 y1 x2 y2, "labels": (N,) int64 in 1..num_classes-1,
"masks": (N, H, W) uint8}`` returns the loss dict; in eval mode ``model(images)``
returns per image ``{"boxes", "labels", "scores", "masks": (N, 1, H, W) float
probabilities}``. The model resizes images itself so that the short side is
``min_size`` (and the long side at most ``max_size``).

Stored like the other models (``model.safetensors`` + ``model.json`` with the
constructor kwargs, :mod:`binpick.models.storage`). ONNX export is not part
of its contract and not needed (the shared model checklist skips it): the
detection post-processing (NMS, per-image proposal and detection counts, mask
pasting) is data-dependent Python that the exporter can only trace for one
image of one size, and inference runs through torch
(:func:`binpick.perception.mask_ap.predict_instances`).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

from torch import nn

from binpick.errors import UnknownNameError
from binpick.models.torchvision_ops import import_torchvision

_tv = import_torchvision()
_detection = _tv.models.detection

__all__ = ["BACKBONES", "MaskRCNNSegmenter", "TinyBackbone", "build_mask_rcnn"]

BACKBONES = ("tiny", "resnet18")
_FPN_LEVELS = 5  # P2–P5 and the max-pooled P6 ("pool"): one anchor size group each


def _conv_bn(c_in: int, c_out: int, stride: int = 1) -> list[nn.Module]:
    return [nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False), nn.BatchNorm2d(c_out),
            nn.ReLU(inplace=True)]


class TinyBackbone(nn.Sequential):
    """``stem`` (3×3 stride 2) and ``layer1``–``layer4``: each a 3×3 stride-2 and a 3×3 convolution with
    BatchNorm and ReLU, so ``layer1``–``layer4`` give C2–C5 at strides 4, 8, 16, 32 with ``widths`` channels."""

    def __init__(self, widths: Sequence[int]) -> None:
        layers: OrderedDict[str, nn.Module] = OrderedDict(stem=nn.Sequential(*_conv_bn(3, widths[0], stride=2)))
        for k, (c_in, c_out) in enumerate(zip([widths[0], *widths[:-1]], widths), start=1):
            layers[f"layer{k}"] = nn.Sequential(*_conv_bn(c_in, c_out, stride=2), *_conv_bn(c_out, c_out))
        super().__init__(layers)


def _backbone_with_fpn(backbone: str, widths: Sequence[int], fpn_channels: int) -> nn.Module:
    if backbone == "tiny":
        body, in_channels = TinyBackbone(widths), list(widths)
    else:
        # weights=None: random initialisation, and torchvision never downloads anything
        body, in_channels = _tv.models.resnet18(weights=None), [64, 128, 256, 512]
    return _detection.backbone_utils.BackboneWithFPN(
        body, return_layers={f"layer{k}": str(k - 1) for k in range(1, 5)}, in_channels_list=in_channels,
        out_channels=fpn_channels)


class MaskRCNNSegmenter(_detection.MaskRCNN):
    """torchvision's Mask R-CNN with a from-scratch FPN backbone, sized for the cell (see the module docstring).

    Args:
        num_classes: object classes + 1 (class 0 is the background), e.g. 3 for the cell's default
            cuboid and octagonal prism.
        backbone: ``"tiny"`` (``widths``-channel conv stages) or ``"resnet18"``.
        min_size, max_size: images are resized so that the short side is ``min_size`` and the long
            side at most ``max_size`` (320×256 crops with the defaults are used as they are).
        widths: channels of the tiny backbone's four stages (ignored for ``resnet18``).
        fpn_channels: channels of every pyramid level, and so of the RPN and RoI heads' inputs.
        anchor_sizes: anchor side lengths in input pixels per pyramid level (P2–P5, P6), the same
            count per level.
        aspect_ratios: anchor height/width ratios, the same at every level.
        box_head_dim: width of the two fully connected layers of the box head (torchvision: 1024).
        mask_head_channels: channels of the mask head's 3×3 convolutions (torchvision: 4 × 256).
        detections_per_image: most instances returned per image.
        proposals_per_image: RPN proposals kept per image at inference (the paper: 1000).
        train_proposals_per_image: RPN proposals kept per pyramid level before, and per image after,
            the RPN's NMS in training (torchvision: 2000, sized for 800×1333 images; 1000 halves the
            NMS time at 320×256).
        rois_per_image: RoIs sampled per image for the box and mask heads in training, a quarter of
            them positive (torchvision: 512; 256 is a third faster for bins of at most ~25 parts).

    ``config`` keeps these kwargs (JSON-ready) for :func:`binpick.models.storage.save_model`.
    """

    OUTPUT = "instances"  # a list of per-image dicts: boxes, labels, scores, masks

    def __init__(self, num_classes: int = 3, backbone: str = "tiny", min_size: int = 256, max_size: int = 320,
                 widths: Sequence[int] = (16, 32, 64, 128), fpn_channels: int = 64,
                 anchor_sizes: Sequence[Sequence[int]] = ((16, 24), (32, 48), (64, 96), (128, 192), (256, 384)),
                 aspect_ratios: Sequence[float] = (0.5, 1.0, 2.0), box_head_dim: int = 256,
                 mask_head_channels: Sequence[int] = (64, 64, 64, 64), detections_per_image: int = 100,
                 proposals_per_image: int = 1000, train_proposals_per_image: int = 1000,
                 rois_per_image: int = 256) -> None:
        config = {"num_classes": int(num_classes), "backbone": str(backbone), "min_size": int(min_size),
                  "max_size": int(max_size), "widths": [int(w) for w in widths], "fpn_channels": int(fpn_channels),
                  "anchor_sizes": [[int(s) for s in level] for level in anchor_sizes],
                  "aspect_ratios": [float(r) for r in aspect_ratios], "box_head_dim": int(box_head_dim),
                  "mask_head_channels": [int(c) for c in mask_head_channels],
                  "detections_per_image": int(detections_per_image), "proposals_per_image": int(proposals_per_image),
                  "train_proposals_per_image": int(train_proposals_per_image),
                  "rois_per_image": int(rois_per_image)}
        _check_config(config)
        c = config["fpn_channels"]
        anchors = _detection.anchor_utils.AnchorGenerator(
            sizes=tuple(tuple(level) for level in config["anchor_sizes"]),
            aspect_ratios=(tuple(config["aspect_ratios"]),) * _FPN_LEVELS)
        n_anchors = anchors.num_anchors_per_location()[0]
        mask_channels = config["mask_head_channels"]
        super().__init__(
            _backbone_with_fpn(config["backbone"], config["widths"], c),
            num_classes=None,  # the box and mask predictors below carry the classes
            min_size=config["min_size"], max_size=config["max_size"],
            rpn_anchor_generator=anchors, rpn_head=_detection.rpn.RPNHead(c, n_anchors),
            rpn_pre_nms_top_n_train=config["train_proposals_per_image"],
            rpn_post_nms_top_n_train=config["train_proposals_per_image"],
            rpn_post_nms_top_n_test=config["proposals_per_image"],
            box_head=_detection.faster_rcnn.TwoMLPHead(c * 7 * 7, config["box_head_dim"]),
            box_predictor=_detection.faster_rcnn.FastRCNNPredictor(config["box_head_dim"], config["num_classes"]),
            box_detections_per_img=config["detections_per_image"],
            box_batch_size_per_image=config["rois_per_image"],
            box_positive_fraction=0.25,  # §III-A: positive to negative RoIs 1:3
            mask_head=_detection.mask_rcnn.MaskRCNNHeads(c, mask_channels, 1),
            mask_predictor=_detection.mask_rcnn.MaskRCNNPredictor(mask_channels[-1], mask_channels[-1],
                                                                  config["num_classes"]))
        self.config = config


def _check_config(config: dict[str, Any]) -> None:
    if config["backbone"] not in BACKBONES:
        raise UnknownNameError("Mask R-CNN backbone", config["backbone"], BACKBONES)
    if config["num_classes"] < 2:
        raise ValueError(f"num_classes counts the background: need >= 2, got {config['num_classes']}")
    if len(config["widths"]) != 4 or min(config["widths"]) < 1:
        raise ValueError(f"widths must be 4 positive channel counts (C2–C5), got {config['widths']}")
    sizes = config["anchor_sizes"]
    if len(sizes) != _FPN_LEVELS or len({len(s) for s in sizes}) != 1 or min(min(s) for s in sizes) < 1:
        raise ValueError(f"anchor_sizes must be {_FPN_LEVELS} groups (P2–P5, P6) of equally many positive "
                         f"sizes, got {sizes}")
    if not config["aspect_ratios"] or min(config["aspect_ratios"]) <= 0:
        raise ValueError(f"aspect_ratios must be positive, got {config['aspect_ratios']}")
    if not config["mask_head_channels"] or min(config["mask_head_channels"]) < 1:
        raise ValueError(f"mask_head_channels must be positive channel counts, got {config['mask_head_channels']}")
    for name in ("min_size", "max_size", "fpn_channels", "box_head_dim", "detections_per_image",
                 "proposals_per_image", "train_proposals_per_image", "rois_per_image"):
        if config[name] < 1:
            raise ValueError(f"{name} must be >= 1, got {config[name]}")


def build_mask_rcnn(num_classes: int = 3, backbone: str = "tiny", min_size: int = 256, max_size: int = 320,
                    **kwargs: Any) -> MaskRCNNSegmenter:
    """A fresh (randomly initialised) :class:`MaskRCNNSegmenter`; ``kwargs`` are its other arguments."""
    return MaskRCNNSegmenter(num_classes=num_classes, backbone=backbone, min_size=min_size, max_size=max_size,
                             **kwargs)
