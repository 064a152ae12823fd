"""Cornell grasp rectangles, the rectangle metric (IoU > 25 %, angle < 30°) and the label reader."""

import logging
import math

import numpy as np
import pytest

from binpick.errors import ConfigError, DatasetError
from binpick.perception.cornell import (
    GraspRectangle,
    read_cornell_file,
    read_cornell_rectangles,
    rectangle_iou,
    rectangle_match,
)

deg = math.radians

# two rectangles of the real pcd0132cpos.txt, a NaN one between them (as in that file)
CPOS = """283 286.999 
284 315 
313 314 
312 285.999
NaN NaN 
256 313 
277 313 
NaN NaN
270 288.92 
271 314 
296 313 
295 287.92
"""


def test_corners_follow_the_cornell_order():
    r = GraspRectangle((100.0, 50.0), 0.0, 40.0, 10.0)
    # jaws close along +u: corners 1–2 are the left jaw (top → bottom), 3–4 the right one (bottom → top)
    np.testing.assert_allclose(r.corners(), [[80, 45], [80, 55], [120, 55], [120, 45]])
    p = r.corners()
    signed_area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    assert signed_area == pytest.approx(-400.0)  # counter-clockwise as displayed (v down)
    r90 = GraspRectangle((0.0, 0.0), deg(90), 40.0, 10.0)  # closing along +v
    np.testing.assert_allclose(r90.corners(), [[5, -20], [-5, -20], [-5, 20], [5, 20]], atol=1e-12)


def test_corners_round_trip_and_angle_wrapping():
    rng = np.random.default_rng(0)
    for _ in range(100):
        c, a = tuple(rng.uniform(0, 640, 2)), rng.uniform(-7, 7)
        r = GraspRectangle(c, a, rng.uniform(5, 80), rng.uniform(5, 40))
        assert 0 <= r.angle_rad < math.pi
        back = GraspRectangle.from_corners(r.corners())
        np.testing.assert_allclose(back.center_px, r.center_px, atol=1e-9)
        assert back.width_px == pytest.approx(r.width_px) and back.height_px == pytest.approx(r.height_px)
        assert math.isclose(back.angle_rad, r.angle_rad, abs_tol=1e-9) or \
            math.isclose(abs(back.angle_rad - r.angle_rad), math.pi, abs_tol=1e-9)
        # the clockwise listing (corners reversed) is the same rectangle
        rev = GraspRectangle.from_corners(r.corners()[[1, 0, 3, 2]])
        assert rectangle_iou(rev, r) == pytest.approx(1.0, abs=1e-5)
    assert GraspRectangle((0, 0), deg(190), 2, 1).angle_rad == pytest.approx(deg(10))
    assert GraspRectangle((0, 0), -1e-17, 2, 1).angle_rad == 0.0
    assert GraspRectangle((1, 2), 0.5, 3, 4) == GraspRectangle(np.array([1.0, 2.0]), 0.5 + math.pi, 3.0, 4.0)


def test_from_real_dataset_corners():
    r = GraspRectangle.from_corners([[283, 286.999], [284, 315], [313, 314], [312, 285.999]])
    np.testing.assert_allclose(r.center_px, (298.0, 300.4995))
    assert r.width_px == pytest.approx(math.hypot(29, -1))  # jaw opening: edges 1→4 and 2→3
    assert r.height_px == pytest.approx(math.hypot(1, 28.001))  # plate length: edges 1→2 and 4→3
    assert r.angle_rad == pytest.approx(math.pi + math.atan2(-1, 29))  # ≈ 178.0°


def test_rectangle_errors():
    with pytest.raises(ConfigError, match="width_px"):
        GraspRectangle((0, 0), 0.0, 0.0, 1.0)
    with pytest.raises(ConfigError, match="height_px"):
        GraspRectangle((0, 0), 0.0, 1.0, float("nan"))
    with pytest.raises(ConfigError, match="center_px"):
        GraspRectangle((0, 0, 0), 0.0, 1.0, 1.0)
    with pytest.raises(ConfigError, match="angle_rad"):
        GraspRectangle((0, 0), float("inf"), 1.0, 1.0)
    with pytest.raises(ConfigError, match=r"\(4, 2\)"):
        GraspRectangle.from_corners(np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="no area"):
        GraspRectangle.from_corners([[0, 0], [0, 0], [5, 0], [5, 0]])


def test_iou_hand_computed():
    a = GraspRectangle((10.0, 10.0), 0.0, 4.0, 2.0)
    assert rectangle_iou(a, a) == pytest.approx(1.0)
    assert rectangle_iou(a, GraspRectangle((30.0, 10.0), 0.0, 4.0, 2.0)) == 0.0  # disjoint
    assert rectangle_iou(a, GraspRectangle((14.0, 10.0), 0.0, 4.0, 2.0)) == 0.0  # touching edges
    # shifted by half its width: intersection 4, union 8 + 8 − 4 = 12
    assert rectangle_iou(a, GraspRectangle((12.0, 10.0), 0.0, 4.0, 2.0)) == pytest.approx(1 / 3)
    # a 2:1 rectangle and itself turned 90° about its centre: a 2 x 2 square in common, 4 / (8 + 8 − 4)
    assert rectangle_iou(a, GraspRectangle((10.0, 10.0), deg(90), 4.0, 2.0)) == pytest.approx(1 / 3, abs=1e-6)
    # a square and itself turned 45°: a regular octagon of area 2(√2 − 1) s², IoU 1/√2
    s = GraspRectangle((300.0, 200.0), 0.0, 50.0, 50.0)
    s45 = GraspRectangle((300.0, 200.0), deg(45), 50.0, 50.0)
    assert rectangle_iou(s, s45) == pytest.approx(2 ** -0.5, abs=1e-6)
    # nested: a 2 x 1 inside a 4 x 2 shares all of its area 2 of a union of 8
    assert rectangle_iou(a, GraspRectangle((10.5, 10.0), 0.0, 2.0, 1.0)) == pytest.approx(0.25)
    b = GraspRectangle((11.0, 10.5), deg(20), 3.0, 2.5)
    assert rectangle_iou(a, b) == pytest.approx(rectangle_iou(b, a), abs=1e-6)


def test_match_needs_both_iou_and_angle():
    truth = GraspRectangle((100.0, 100.0), deg(1), 40.0, 20.0)
    assert rectangle_match(GraspRectangle((100.0, 100.0), deg(179), 40.0, 20.0), [truth])  # 2° apart mod 180°
    assert rectangle_match(GraspRectangle((100.0, 100.0), deg(-150), 40.0, 20.0), [truth])  # ≡ 30°: 29° apart
    assert not rectangle_match(GraspRectangle((100.0, 100.0), deg(32), 40.0, 20.0), [truth])  # 31° apart
    assert not rectangle_match(GraspRectangle((100.0, 100.0), deg(91), 40.0, 20.0), [truth])
    # same angle but IoU 1/3 passes, IoU 0.2 (shifted by 2/3 of the width: 1/5) does not
    assert rectangle_match(GraspRectangle((120.0, 100.0), deg(1), 40.0, 20.0), [truth]) is True
    shift = 80 / 3 * np.array([math.cos(deg(1)), math.sin(deg(1))])  # along the closing direction
    far = GraspRectangle(tuple(np.array([100.0, 100.0]) + shift), deg(1), 40.0, 20.0)
    assert rectangle_iou(far, truth) == pytest.approx(0.2, abs=1e-5)
    assert not rectangle_match(far, [truth])
    # ANY truth rectangle: one far away at the right angle and one close at the wrong angle do not match …
    distractors = [GraspRectangle((400.0, 400.0), deg(1), 40.0, 20.0),
                   GraspRectangle((100.0, 100.0), deg(60), 40.0, 20.0)]
    pred = GraspRectangle((102.0, 99.0), deg(5), 38.0, 22.0)
    assert not rectangle_match(pred, distractors)
    assert rectangle_match(pred, [*distractors, truth])  # … but adding a good one does
    assert not rectangle_match(pred, [])
    assert rectangle_match(pred, [truth], iou_min=0.0, angle_max_rad=deg(5))
    assert not rectangle_match(pred, [truth], angle_max_rad=deg(3))
    with pytest.raises(ConfigError, match="iou_min"):
        rectangle_match(pred, [truth], iou_min=1.0)
    with pytest.raises(ConfigError, match="angle_max_rad"):
        rectangle_match(pred, [truth], angle_max_rad=deg(100))


def test_reader_skips_and_counts_nan_rectangles(tmp_path, caplog):
    f = tmp_path / "pcd0132cpos.txt"
    f.write_text(CPOS)
    got = read_cornell_file(f)
    assert got.path == f and len(got.rectangles) == 2
    assert got.skipped_lines == (5,) and got.n_skipped == 1
    first = got.rectangles[0]
    assert first == GraspRectangle.from_corners([[283, 286.999], [284, 315], [313, 314], [312, 285.999]])
    assert got.rectangles[1].center_px == pytest.approx((283.0, 300.96))
    with caplog.at_level(logging.INFO, logger="binpick.perception.cornell"):
        rects = read_cornell_rectangles(str(f))
    assert rects == list(got.rectangles)
    assert "skipped 1 rectangle" in caplog.text and "lines 5" in caplog.text
    # blank lines (a trailing one, CRLF endings) are ignored
    g = tmp_path / "pcd0001cneg.txt"
    g.write_bytes(b"1 2\r\n1 12\r\n\r\n21 12\r\n21 2\r\n\r\n")
    (r,) = read_cornell_rectangles(g)
    assert (r.center_px, r.width_px, r.height_px, r.angle_rad) == ((11.0, 7.0), 20.0, 10.0, 0.0)
    assert read_cornell_rectangles(_write(tmp_path, "")) == []


def _write(tmp_path, text: str, name: str = "pcd0100cpos.txt"):
    f = tmp_path / name
    f.write_text(text)
    return f


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("1 2\n3 4\n5 6\n", r"3 corner lines, not a multiple of 4.*from line 1"),
        ("1 2\n3 4\n5 6\n7 8\n9 10\n", r"5 corner lines.*from line 5"),
        ("1 2\n3 4\n5 x\n7 8\n", r":3: expected two numbers"),
        ("1 2\n3 4 5\n5 6\n7 8\n", r":2: expected two numbers"),
        ("1 2\n3\n5 6\n7 8\n", r":2: expected two numbers"),
        ("1 2\n3 inf\n5 6\n7 8\n", r":2: infinite coordinate"),
        ("0 0\n0 0\n5 0\n5 0\n", r":1: degenerate rectangle"),
    ],
)
def test_reader_errors_name_file_and_line(tmp_path, text, match):
    f = _write(tmp_path, text)
    with pytest.raises(DatasetError, match=match) as e:
        read_cornell_rectangles(f)
    assert str(f) in str(e.value)


def test_reader_missing_file(tmp_path):
    with pytest.raises(DatasetError, match="cannot read Cornell label file"):
        read_cornell_file(tmp_path / "pcd9999cpos.txt")


def test_scoring_a_folder_with_a_predictor(tmp_path):
    import cv2

    from binpick.perception.cornell import score_cornell_folder

    truth = GraspRectangle((100.0, 80.0), 0.0, 40.0, 20.0)
    for k, name in enumerate(("pcd0100", "pcd0101")):
        cv2.imwrite(str(tmp_path / f"{name}r.png"), np.zeros((160, 200, 3), np.uint8))
        (tmp_path / f"{name}cpos.txt").write_text("".join(f"{x} {y}\n" for x, y in truth.corners()))
    (tmp_path / "pcd0102cpos.txt").write_text("")  # no image, no rectangle: skipped
    answers = iter([((101.0, 79.0), np.radians(10.0)), ((100.0, 80.0), np.radians(60.0))])
    score = score_cornell_folder(tmp_path, lambda rgb: next(answers))
    assert (score.images, score.correct, score.skipped) == (2, 1, 1) and score.accuracy == 0.5
