"""Cut-and-paste synthesis of training data (paper §3.1): RGBA part cut-outs pasted
on background photos with the resize coefficient η of eq (1)–(9), on the grid and
rotations of eq (10)–(12), with point labels (series 1) or class masks (series 2).

Public API: :func:`synthesize`, :func:`export_coco`, :func:`bench_synthesis`,
:class:`SynthConfig` / :func:`series1_config` / :func:`series2_config`,
:class:`AugmentConfig`, :class:`PartSpec`, :class:`InterferentSpec`, and seed 000's
dataset variants A–D (:func:`variant_config`, :data:`VARIANTS`).
"""

from binpick.synth.bench import bench_synthesis
from binpick.synth.coco import export_coco
from binpick.synth.config import AugmentConfig, SynthConfig, series1_config, series2_config, variant_config
from binpick.synth.dataset import SynthesisReport, synthesize
from binpick.synth.inputs import InterferentSpec, PartSpec
from binpick.synth.variants import DEFAULT_VARIANT, VARIANTS, get_variant

__all__ = ["synthesize", "SynthesisReport", "export_coco", "bench_synthesis", "SynthConfig", "AugmentConfig",
           "series1_config", "series2_config", "PartSpec", "InterferentSpec", "VARIANTS", "DEFAULT_VARIANT",
           "get_variant", "variant_config"]
