import pytest

from binpick.cell.sim.config import SimCellConfig
from binpick.config_override import apply_overrides
from binpick.errors import ConfigError, UnknownNameError


def test_overrides_parse_with_the_field_type():
    cfg = apply_overrides(SimCellConfig(), [
        "faults.slip_rate=0.25", "n_parts=7", "contamination=true", "cameras.overhead.width=800",
        "cameras.wrist_left.dist=-0.1,0.02,0,0,0", "bin.center_xy_m=0.5,0.1",
    ])
    assert cfg.faults.slip_rate == 0.25 and cfg.n_parts == 7 and cfg.contamination is True
    assert cfg.camera("overhead").width == 800
    assert cfg.camera("wrist_left").dist == (-0.1, 0.02, 0.0, 0.0, 0.0)
    assert cfg.bin.center_xy_m == (0.5, 0.1)
    assert SimCellConfig().n_parts == 12  # the default is untouched


def test_unknown_keys_list_the_valid_ones():
    with pytest.raises(UnknownNameError, match="faults.slip_rate"):
        apply_overrides(SimCellConfig(), ["faults.wobble=1"])
    with pytest.raises(UnknownNameError, match="wrist_left"):
        apply_overrides(SimCellConfig(), ["cameras.side.width=10"])


@pytest.mark.parametrize("bad", ["n_parts=many", "contamination=maybe", "faults.slip_rate=2", "n_parts"])
def test_bad_values_are_config_errors(bad):
    with pytest.raises(ConfigError):
        apply_overrides(SimCellConfig(), [bad])


def test_a_choice_field_takes_only_its_choices():
    from binpick.training.config import TrainConfig

    assert apply_overrides(TrainConfig(), ["class_weights=inverse_sqrt"]).class_weights == "inverse_sqrt"
    assert apply_overrides(TrainConfig(), ["schedule=plateau"]).schedule == "plateau"
    with pytest.raises(UnknownNameError, match="inverse_sqrt"):
        apply_overrides(TrainConfig(), ["class_weights=heavy"])


def test_an_optional_number_takes_a_number_or_none():
    from binpick.training.config import TrainConfig

    assert apply_overrides(TrainConfig(), ["max_samples=20"]).max_samples == 20
    assert apply_overrides(TrainConfig(max_samples=20), ["max_samples=none"]).max_samples is None
