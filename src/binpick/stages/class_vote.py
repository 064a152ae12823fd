"""A perceive stage that names the class of another stage's candidates: a vote over each instance.

The instances come from elsewhere (the depth's class-agnostic segments, whose borders follow the geometry);
a per-pixel class map (a U-Net's surface and border classes, seed 002) only says what each instance is:
its class is the object class most of its mask's pixels vote for, so a few wrong pixels at an outline
change nothing. Runs on files too (it needs only the colour image).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.cell.interface import Frame
from binpick.errors import ConfigError
from binpick.perception.networks import Classify
from binpick.pipeline.candidate import Candidate
from binpick.pipeline.stages import Perceive, StageContext

__all__ = ["ClassVote", "vote_class"]


def vote_class(class_map: np.ndarray, mask: np.ndarray, n_classes: int) -> tuple[int, float]:
    """``(object class 1..n_classes, share of the mask's pixels voting for it)``, or ``(0, 0.0)`` when no
    pixel of ``mask`` is an object pixel.

    Args:
        class_map: ``(H, W)`` class ids: 0 background, ``k`` the surface of class ``k``, ``n_classes + k`` its
            border (both vote ``k``).
        mask: ``(H, W)`` bool, the instance (resized to ``class_map`` by nearest neighbour if it differs).
        n_classes: the object classes ``K``.
    """
    m = np.asarray(mask, bool)
    if m.shape != class_map.shape:
        m = cv2.resize(m.astype(np.uint8), (class_map.shape[1], class_map.shape[0]),
                       interpolation=cv2.INTER_NEAREST).astype(bool)
    ids = np.asarray(class_map)[m].astype(np.int64)
    ids = ids[(ids > 0) & (ids <= 2 * n_classes)]
    if not len(ids) or not m.any():
        return 0, 0.0
    votes = np.bincount((ids - 1) % n_classes + 1, minlength=n_classes + 1)
    k = int(np.argmax(votes[1:])) + 1
    return k, float(votes[k]) / float(m.sum())


@dataclass(frozen=True, eq=False)
class ClassVote:
    """Perceive stage: ``inner``'s candidates, each named by the vote of its mask over ``classify``'s map.

    Attributes:
        inner: the stage that finds the instances (its candidates must carry masks).
        classify: colour image → per-pixel class ids (see :func:`vote_class`).
        class_names: the object classes' names, class 1 first.
        min_share: an instance whose winning class holds less than this share of its pixels stays unnamed
            (it goes to the tray's default place).
    """

    inner: Perceive
    classify: Classify
    class_names: tuple[str, ...]
    min_share: float = 0.3
    name: str = "class_vote"

    def __post_init__(self) -> None:
        if not self.class_names:
            raise ConfigError("class_vote: class_names is empty; give the classes the class map knows")
        if not 0.0 <= self.min_share <= 1.0:
            raise ConfigError(f"class_vote: min_share must be in [0, 1], got {self.min_share}")

    def perceive(self, frames: Sequence[Frame], ctx: StageContext) -> list[Candidate]:
        candidates = list(self.inner.perceive(frames, ctx))
        if not candidates:
            ctx.metric(self.name, vote_s=0.0, classified=0)
            return []
        t0 = time.perf_counter()
        frame = frames[0]
        class_map = np.asarray(self.classify(np.ascontiguousarray(frame.rgb)))
        k_max = len(self.class_names)
        votes: dict[object, tuple[int, float]] = {}  # one vote per instance (its sites share its mask)
        out = []
        for c in candidates:
            if c.mask is None:
                out.append(c)
                continue
            key = c.extras.get("segment", id(c.mask))
            if key not in votes:
                votes[key] = vote_class(class_map, c.mask, k_max)
            k, share = votes[key]
            named = k >= 1 and share >= self.min_share
            out.append(c.but(c.stage, extras={"class_id": k if named else None, "class_share": share},
                             class_name=self.class_names[k - 1] if named else None))
        ctx.metric(self.name, vote_s=time.perf_counter() - t0, classified=len(votes))  # the class map and votes
        return out
