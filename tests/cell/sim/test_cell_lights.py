"""Light presets and contamination change what the cameras see, deterministically."""

import numpy as np
import pytest

from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import SimCellConfig


def _cell(**kw) -> SimCell:
    return SimCell(SimCellConfig(parts=("cube",), n_parts=3, seed=kw.pop("seed", 0), **kw))


def test_weak_light_is_darker_than_strong_light():
    strong = _cell(light="strong").capture("overhead").rgb.mean()
    weak = _cell(light="weak").capture("overhead").rgb.mean()
    assert weak < 0.6 * strong


def test_mixed_light_is_drawn_per_episode_and_repeats_with_the_seed():
    a, b, c = _cell(light="mixed", seed=1), _cell(light="mixed", seed=1), _cell(light="mixed", seed=2)
    assert a.light == b.light and a.light != c.light
    np.testing.assert_array_equal(a.capture("overhead").rgb, b.capture("overhead").rgb)


def test_contamination_adds_interferents_that_are_not_parts():
    clean, dirty = _cell(contamination=False, seed=4), _cell(contamination=True, seed=4)
    assert dirty.model.ngeom > clean.model.ngeom
    inst = dirty.render_truth("overhead")["instances"]
    assert set(np.unique(inst)) <= {0, 1, 2, 3}  # interferents are background in the ground truth


@pytest.mark.parametrize("camera", ["overhead", "wrist_left", "wrist_right", "wrist_center"])
def test_sensor_noise_is_optional_and_seeded(camera):
    from binpick.config_override import apply_overrides

    cfg = apply_overrides(SimCellConfig(parts=("cube",), n_parts=2), [f"cameras.{camera}.noise_sigma_dn=4"])
    a, b = SimCell(cfg).capture(camera).rgb, SimCell(cfg).capture(camera).rgb
    clean = SimCell(SimCellConfig(parts=("cube",), n_parts=2)).capture(camera).rgb
    np.testing.assert_array_equal(a, b)
    assert 2.0 < np.abs(a.astype(float) - clean).mean() < 6.0
