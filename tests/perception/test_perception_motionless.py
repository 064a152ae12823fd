"""Seed 000 §3: motionless = moved less than 12 mm over 1 s."""

import numpy as np

from binpick.perception.motionless import is_motionless


def _track(positions, dt=0.25):
    return [(i * dt, np.array(p, float)) for i, p in enumerate(positions)]


def test_still_part_after_one_second():
    assert is_motionless(_track([[0.30, 0.10]] * 5))


def test_needs_a_full_window():
    assert not is_motionless(_track([[0.30, 0.10]] * 4))  # spans 0.75 s
    assert not is_motionless([])


def test_drift_under_and_over_the_tolerance():
    under = _track([[0.30 + 0.0025 * i, 0.10] for i in range(5)])  # 10 mm over the window
    over = _track([[0.30 + 0.0035 * i, 0.10] for i in range(5)])  # 14 mm
    assert is_motionless(under)
    assert not is_motionless(over)


def test_only_the_last_window_counts():
    moving_then_still = _track([[0.0, 0.0], [0.1, 0.0]] + [[0.2, 0.0]] * 5)
    assert is_motionless(moving_then_still)
