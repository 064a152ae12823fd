"""Naming another stage's instances by a vote of their pixels over a class map."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.errors import ConfigError
from binpick.pipeline.avoid import AvoidConfig, AvoidList
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import StageContext
from binpick.stages.class_vote import ClassVote, vote_class


def test_surface_and_border_pixels_vote_for_their_class():
    cmap = np.zeros((20, 20), np.uint8)
    cmap[2:10, 2:10] = 2  # the surface of class 2 of 3
    cmap[2:10, 9] = 5  # its border (3 + 2)
    cmap[2:4, 2:4] = 1  # a few wrong pixels
    mask = np.zeros((20, 20), bool)
    mask[2:10, 2:10] = True
    k, share = vote_class(cmap, mask, 3)
    assert k == 2 and share == pytest.approx(60 / 64)
    assert vote_class(cmap, np.zeros((20, 20), bool), 3) == (0, 0.0)
    assert vote_class(np.zeros((20, 20), np.uint8), mask, 3) == (0, 0.0)  # all background
    small = mask[::2, ::2]  # a mask of another size is resized to the map's
    assert vote_class(cmap, small, 3)[0] == 2


class _Fixed:
    name = "fixed"

    def __init__(self, candidates):
        self.candidates = candidates

    def perceive(self, frames, ctx):
        return list(self.candidates)


def test_candidates_are_named_by_their_instance_and_weak_votes_stay_unnamed():
    left = np.zeros((10, 20), bool)
    left[:, :10] = True
    right = ~left
    cmap = np.where(left, 1, 0).astype(np.uint8)
    cmap[0, 10:] = 2  # the right instance: 10 of its 100 pixels say class 2, the rest background
    cands = [Candidate.suction(np.zeros(3), None, "depth_suction", mask=left, extras={"segment": 1}),
             Candidate.suction(np.ones(3), None, "depth_suction", mask=left, extras={"segment": 1}),
             Candidate.suction(np.ones(3), None, "depth_suction", mask=right, extras={"segment": 2}),
             Candidate.suction(np.ones(3), None, "depth_suction")]
    calls = []

    def classify(rgb):
        calls.append(rgb.shape)
        return cmap

    stage = ClassVote(_Fixed(cands), classify, ("cube", "cuboid"))
    frame = type("F", (), {"rgb": np.zeros((10, 20, 3), np.uint8)})()
    ctx = StageContext(None, AvoidList(AvoidConfig()))
    out = stage.perceive([frame], ctx)
    assert [c.class_name for c in out] == ["cube", "cube", None, None]
    assert out[0].extras["class_id"] == 1 and out[2].extras["class_id"] is None
    assert out[2].extras["class_share"] == pytest.approx(0.1)
    assert out[0].stage == "depth_suction" and len(calls) == 1
    assert ctx.metrics["class_vote"]["classified"] == 2
    assert stage.perceive([frame], ctx) != [] and ClassVote(_Fixed([]), classify, ("a",)).perceive([frame], ctx) == []


def test_a_vote_needs_classes():
    with pytest.raises(ConfigError, match="class_names"):
        ClassVote(_Fixed([]), lambda rgb: rgb, ())
