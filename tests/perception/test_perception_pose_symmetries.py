"""The symmetries of a square patch: a group, acting alike on patches and labels; invalid inputs."""

import numpy as np
import pytest

from binpick.errors import ConfigError, ImageError, UnknownNameError
from binpick.perception.pose_symmetries import (
    OCCLUSION_SYMMETRIES,
    SYMMETRIES,
    PatchSymmetry,
    apply_to_patch,
    compose_symmetries,
    invert_symmetry,
    transform_normal,
    transform_occlusion_label,
    transform_position,
)


def test_group_properties():
    rng = np.random.default_rng(0)
    patch = rng.integers(0, 256, (6, 6, 3), dtype=np.uint8)
    n, c = rng.normal(size=3), np.array([40.0, 3.0, 11.0])
    assert len({apply_to_patch(g, patch).tobytes() for g in SYMMETRIES}) == 8
    for g in SYMMETRIES:
        gi = invert_symmetry(g)
        assert compose_symmetries(g, gi) == compose_symmetries(gi, g) == PatchSymmetry()
        np.testing.assert_array_equal(apply_to_patch(gi, apply_to_patch(g, patch)), patch)
        for h in SYMMETRIES:
            gh = compose_symmetries(g, h)
            np.testing.assert_array_equal(apply_to_patch(gh, patch), apply_to_patch(g, apply_to_patch(h, patch)))
            np.testing.assert_allclose(transform_normal(gh, n), transform_normal(g, transform_normal(h, n)))
            np.testing.assert_allclose(transform_position(gh, c, 16),
                                       transform_position(g, transform_position(h, c, 16), 16))
    four = set(OCCLUSION_SYMMETRIES)
    assert {compose_symmetries(g, h) for g in four for h in four} == four  # a subgroup


def test_errors():
    with pytest.raises(ConfigError, match="vertical"):
        transform_occlusion_label(PatchSymmetry(1, False), "left")
    with pytest.raises(UnknownNameError, match="valid occlusion labels: left, right, same"):
        transform_occlusion_label(PatchSymmetry(), "up")
    with pytest.raises(ConfigError):
        PatchSymmetry(4, False)
    with pytest.raises(ImageError, match="square"):
        apply_to_patch(PatchSymmetry(), np.zeros((4, 5)))
