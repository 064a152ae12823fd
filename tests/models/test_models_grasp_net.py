"""Seed 003's grasp-angle network: AlexNet's layer pattern, the paper's and binpick's sizes."""

import pytest
import torch

from binpick.models import build_model
from binpick.models.grasp_net import (
    ALEXNET_CONV_WIDTHS,
    DEFAULT_INPUT_SIZE,
    N_OUTPUTS,
    PAPER_FC_WIDTHS,
    PAPER_PARAMS,
    GraspAngleNet,
    grasp_net_feature_side,
    grasp_net_param_count,
)
from binpick.perception.grasp_angles import N_ANGLE_BINS
from binpick.training import default_train_config


def _params(model):
    return sum(p.numel() for p in model.parameters())


def test_the_papers_size_has_45_7_million_parameters():
    # five AlexNet convolutions (96-256-384-384-256), FC 4096 and 1024, 18 outputs, a 224×224 patch
    with torch.device("meta"):  # count without allocating 183 MB of weights
        paper = GraspAngleNet(224, ALEXNET_CONV_WIDTHS, PAPER_FC_WIDTHS)
    assert _params(paper) == PAPER_PARAMS == 45_713_810
    assert grasp_net_param_count(224, ALEXNET_CONV_WIDTHS, PAPER_FC_WIDTHS) == PAPER_PARAMS
    assert grasp_net_feature_side(224) == 6  # AlexNet's 6×6×256 = 9216 features


@pytest.mark.parametrize("size", [63, 64, 96, 112, 128])
def test_param_count_formula_matches_the_class(size):
    model = GraspAngleNet(size)
    assert _params(model) == grasp_net_param_count(size)
    assert model(torch.zeros(2, 3, size, size)).shape == (2, 18)


def test_default_is_the_scaled_network_at_the_grasp_kinds_input_size():
    model = build_model("grasp")
    assert model.config["conv_widths"] == [24, 64, 96, 96, 64] and model.config["fc_widths"] == [512, 256]
    assert _params(model) == 508_530
    # `binpick bench models` builds the default model at the training kind's input size
    w, h = default_train_config("grasp").input_size
    assert (3, h, w) == model.input_shape == GraspAngleNet.BENCH_INPUT_SHAPE == (3, DEFAULT_INPUT_SIZE, DEFAULT_INPUT_SIZE)


def test_one_output_per_angle_bin():
    assert N_OUTPUTS == N_ANGLE_BINS == 18


def test_layers_follow_alexnet():
    m = build_model("grasp")
    convs = [x for x in m.features if isinstance(x, torch.nn.Conv2d)]
    assert [(c.kernel_size[0], c.stride[0]) for c in convs] == [(11, 4), (5, 1), (3, 1), (3, 1), (3, 1)]
    kinds = [type(x).__name__ for x in m.features]
    pools = [i for i, k in enumerate(kinds) if k == "MaxPool2d"]
    conv_idx = [i for i, k in enumerate(kinds) if k == "Conv2d"]
    assert [sum(c < p for c in conv_idx) for p in pools] == [1, 2, 5]  # pooled after convolutions 1, 2, 5
    linears = [x for x in m.classifier if isinstance(x, torch.nn.Linear)]
    assert [x.out_features for x in linears] == [512, 256, 18]
    assert sum(isinstance(x, torch.nn.Dropout) for x in m.classifier) == 2


def test_dropout_acts_only_in_training():
    torch.manual_seed(0)
    m = build_model("grasp", input_size=64)
    x = torch.rand(4, 3, 64, 64)
    m.train()
    assert not torch.equal(m(x), m(x))
    m.eval()
    assert torch.equal(m(x), m(x))


@pytest.mark.parametrize("kwargs", [{"input_size": 62}, {"conv_widths": [8, 8, 8, 8]}, {"fc_widths": [0, 4]},
                                    {"dropout": 1.0}])
def test_bad_sizes_are_refused(kwargs):
    with pytest.raises(ValueError):
        GraspAngleNet(**kwargs)
