"""Learning from failures: a candidate's chance of success, fitted on the cell's own logged attempts.

This is seed 003's self-supervision applied to suction. Seed 003 labels grasp
patches by whether the robot's own grasp held. Here, every executed attempt
in an attempt log (:mod:`binpick.pipeline.attempt_log`) is one labelled
sample. The label is whether the part was delivered. The inputs are the
measures the proposing stage gave the candidate (:data:`FEATURES`: a suction
site's seal score, tilt, lip-ring share and RMS, whether it is covered, its
part's height). The model is L2-regularised logistic regression on
standardised inputs, fitted by Newton's method. It has six weights, so the
few hundred attempts of a handful of bins are enough for it, and it is stored
as JSON.

:func:`fit_outcome_scorer` returns None while the log holds too few failures
or successes to learn from. In a cell that rarely fails, that is the usual
state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.errors import DatasetError
from binpick.json_artefact import read_json_artefact

__all__ = ["FEATURES", "FORMAT", "OutcomeScorer", "attempt_sample", "fit_outcome_scorer", "load_outcome_scorer",
           "save_outcome_scorer"]

FORMAT = "binpick-outcome-scorer/1"
FEATURES = ("score", "tilt_deg", "ring_share", "ring_rms_m", "covered", "height_m")
"""A suction candidate's measures, as :class:`~binpick.stages.depth_suction.DepthSuction` gives them: seal
score in [0, 1], tilt from straight down in degrees, the share of the cup's lip ring with depth, the ring's
RMS distance from its plane in metres, covered (1) or not (0), the part's height above the support in metres."""


@dataclass(frozen=True)
class OutcomeScorer:
    """``P(success | x) = σ(bias + weights · (x - mean) / scale)`` over ``features``.

    Attributes:
        features: input names, in order.
        mean, scale: standardisation of each input (scale ≥ 1e-9).
        weights, bias: the fitted logistic model.
        n_attempts, n_failures: the samples it was fitted on.
        l2: the ridge weight it was fitted with.
    """

    features: tuple[str, ...]
    mean: tuple[float, ...]
    scale: tuple[float, ...]
    weights: tuple[float, ...]
    bias: float
    n_attempts: int
    n_failures: int
    l2: float

    def probability(self, x: Mapping[str, object]) -> float:
        """The chance of success of a candidate with measures ``x``; an input ``x`` lacks counts as its mean."""
        z = self.bias
        for name, m, s, w in zip(self.features, self.mean, self.scale, self.weights):
            v = x.get(name)
            if isinstance(v, (bool, int, float)) and math.isfinite(float(v)):
                z += w * (float(v) - m) / s
        return 1.0 / (1.0 + math.exp(-max(-60.0, min(60.0, z))))


def attempt_sample(entry: Mapping[str, object],
                   features: Sequence[str] = FEATURES) -> tuple[list[float], bool] | None:
    """``(inputs, delivered)`` of one attempt-log entry: the candidate's measures (its logged features,
    then its summary's ``score`` and ``tilt_deg``) and its outcome; None for a candidate no pick was run on,
    or one that lacks a measure."""
    if not entry.get("executed"):
        return None
    known: dict[str, object] = {}
    for source in (entry.get("candidate"), entry.get("features")):
        if isinstance(source, Mapping):
            known.update(source)
    row = []
    for name in features:
        v = known.get(name)
        if not isinstance(v, (bool, int, float)) or not math.isfinite(float(v)):
            return None
        row.append(float(v))
    return row, bool(entry.get("success"))


def fit_outcome_scorer(entries: Sequence[Mapping[str, object]], l2: float = 1.0, min_failures: int = 3,
                       min_successes: int = 3, features: Sequence[str] = FEATURES,
                       iterations: int = 50) -> OutcomeScorer | None:
    """Fit on the executed attempts of ``entries`` (attempt-log lines); None with fewer than
    ``min_failures`` failures or ``min_successes`` successes among them.

    Args:
        l2: ridge weight on the standardised weights (not on the bias); with few failures it keeps the
            model near the base rate.
        iterations: Newton steps at most (it stops when a step changes no weight by more than 1e-9).
    """
    if l2 <= 0:
        raise ValueError(f"l2 must be positive (e.g. 1.0), got {l2}")
    if min_failures < 1 or min_successes < 1:
        raise ValueError(f"min_failures and min_successes must be >= 1 (a model needs both outcomes), got "
                         f"{min_failures} and {min_successes}")
    samples = [s for s in (attempt_sample(e, features) for e in entries) if s is not None]
    y = np.array([ok for _x, ok in samples], float)
    n_fail = int((y == 0).sum())
    if n_fail < min_failures or int(y.sum()) < min_successes:
        return None
    X = np.array([x for x, _ok in samples], float)
    mean, scale = X.mean(axis=0), np.maximum(X.std(axis=0), 1e-9)
    A = np.column_stack([np.ones(len(X)), (X - mean) / scale])
    penalty = np.diag([0.0] + [l2] * X.shape[1])
    w = np.zeros(A.shape[1])
    w[0] = math.log((y.mean() + 1e-9) / (1 - y.mean() + 1e-9))
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-np.clip(A @ w, -60, 60)))
        grad = A.T @ (p - y) + penalty @ w
        hess = (A * (p * (1 - p))[:, None]).T @ A + penalty + 1e-9 * np.eye(A.shape[1])
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-9:
            break
    return OutcomeScorer(tuple(features), tuple(float(v) for v in mean), tuple(float(v) for v in scale),
                         tuple(float(v) for v in w[1:]), float(w[0]), len(samples), n_fail, float(l2))


def save_outcome_scorer(scorer: OutcomeScorer, path: Path) -> Path:
    """Write ``scorer`` as JSON (atomically); returns ``path``."""
    write_json_atomic(Path(path), {"format": FORMAT, **dataclasses.asdict(scorer)})
    return Path(path)


def load_outcome_scorer(path: Path) -> OutcomeScorer:
    """Read a scorer written by :func:`save_outcome_scorer`.

    Raises:
        DatasetError: missing, unreadable, not a binpick outcome scorer, or inconsistent.
    """
    path = Path(path)
    info = read_json_artefact(path, FORMAT, "binpick outcome scorer", "fit an outcome scorer on an attempt log first",
                              "fit the outcome scorer again")
    try:
        n = len(info["features"])
        scorer = OutcomeScorer(tuple(str(f) for f in info["features"]), *(tuple(float(v) for v in info[k])
                                                                          for k in ("mean", "scale", "weights")),
                               float(info["bias"]), int(info["n_attempts"]), int(info["n_failures"]),
                               float(info["l2"]))
    except (KeyError, TypeError, ValueError):
        raise DatasetError(f"{path} lacks a field of a binpick outcome scorer: fit it again") from None
    if not (len(scorer.mean) == len(scorer.scale) == len(scorer.weights) == n) or min(scorer.scale, default=1) <= 0:
        raise DatasetError(f"{path} has {n} features but {len(scorer.weights)} weights: fit it again")
    return scorer
