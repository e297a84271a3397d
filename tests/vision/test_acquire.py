"""The target detector: size and shape tests, coarse whole-frame scans, learning a colour from a box."""

import math

import pytest

from bench.sequences import Ball, Scene
from tests.vision.conftest import orange_class
from vision.acquire import TargetDetector, learn_target_colour, shape_ok
from vision.config import TargetConfig
from vision.types import Detection, Rect


def scene():
    return Scene(640, 480, balls=[Ball(-0.8, 0.0, 3.0), Ball(0.0, 0.2, 1.2), Ball(0.7, -0.3, 4.0)])


def test_coarse_scan_finds_the_same_blobs_measured_at_full_resolution():
    img, truth, _ = scene().frame(0)
    full = TargetDetector(TargetConfig(colours=[orange_class()]), coarse=1).detect(img)
    coarse = TargetDetector(TargetConfig(colours=[orange_class()]), coarse=2).detect(img)
    assert len(full) == 3
    assert [(d.box, d.area, d.centroid) for d in coarse] == [(d.box, d.area, d.centroid) for d in full]


def test_window_limits_the_search_and_keeps_full_frame_coordinates():
    img, truth, _ = scene().frame(0)
    det = TargetDetector(TargetConfig(colours=[orange_class()]))
    (u, v), r = truth[1].centre, truth[1].radius
    found = det.detect(img, Rect(int(u - 2 * r), int(v - 2 * r), int(4 * r), int(4 * r)))
    assert len(found) == 1 and math.dist(found[0].centroid, (u, v)) < 0.5


def test_size_and_shape_filters():
    img, truth, _ = scene().frame(0)
    areas = sorted(math.pi * t.radius ** 2 for t in truth)
    big_only = TargetDetector(TargetConfig(colours=[orange_class()], min_area=areas[1] * 1.2)).detect(img)
    assert len(big_only) == 1
    assert TargetDetector(TargetConfig(colours=[orange_class()], shape="wide")).detect(img) == []
    assert len(TargetDetector(TargetConfig(colours=[orange_class()], shape="round")).detect(img)) == 3


@pytest.mark.parametrize("shape,aspect,fill,ok", [("round", 1.0, 0.78, True), ("round", 1.0, 1.0, False),
                                                  ("square", 1.0, 1.0, True), ("tall", 0.5, 0.9, True),
                                                  ("wide", 0.5, 0.9, False), ("any", 9.0, 0.1, True)])
def test_shape_rules(shape, aspect, fill, ok):
    d = Detection(box=Rect(0, 0, 10, 10), centroid=(5, 5), area=50, aspect=aspect, fill=fill)
    assert shape_ok(shape, d) is ok


def test_no_colours_detects_nothing():
    img, _, _ = scene().frame(0)
    assert TargetDetector(TargetConfig()).detect(img) == []


def test_learnt_colour_covers_the_ball_and_not_the_background():
    sc = Scene(320, 240, balls=[Ball(0.0, 0.0, 2.0)], light_drift=0.2)
    img, truth, _ = sc.frame(0)
    (u, v), r = truth[0].centre, truth[0].radius
    cls = learn_target_colour(img, Rect(int(u - r), int(v - r), int(2 * r + 1), int(2 * r + 1)))
    for i in (0, 30, 60, 90):  # through the lighting swing
        img, truth, _ = sc.frame(i)
        found = TargetDetector(TargetConfig(colours=[cls])).detect(img)
        assert len(found) == 1
        assert found[0].area == pytest.approx(math.pi * truth[0].radius ** 2, rel=0.1)


def test_learning_outside_the_image_is_named():
    img, _, _ = scene().frame(0)
    with pytest.raises(ValueError, match="outside"):
        learn_target_colour(img, Rect(5000, 5000, 10, 10))


def test_a_loosely_drawn_box_still_learns_the_target_not_the_background():
    sc = Scene(320, 240, balls=[Ball(-0.5, 0.0, 2.0)])
    img, truth, _ = sc.frame(0)
    (u, v), r = truth[0].centre, truth[0].radius
    box = Rect(int(u - r + r), int(v - r + r / 3), int(1.6 * r), int(1.6 * r))  # off to one side
    cls = learn_target_colour(img, box)
    found = TargetDetector(TargetConfig(colours=[cls])).detect(img)
    assert len(found) == 1
    assert found[0].area == pytest.approx(math.pi * r * r, rel=0.1)


def _red_ball_class():
    from vision.colour import ColourClassConfig
    # configs/sim.yaml's ball class
    return ColourClassConfig(name="ball", space="hsv", centre=[0.0, 210.0, 150.0], lower=[5.0, 70.0, 120.0],
                             upper=[5.0, 45.0, 105.0])


@pytest.mark.parametrize("centre, cut", [((160, 250), "bottom"), ((160, -10), "top"), ((-15, 120), "left"),
                                         ((335, 120), "right"), ((-10, 250), "corner")])
def test_a_round_target_cut_by_the_frame_edge_is_still_round(centre, cut):
    # A near ball half under the bottom of the view (sim world 20 of --seed 1, at 0.4 m) failed the aspect
    # test and was lost while most of it was in sight.
    import cv2
    import numpy as np

    img = np.full((240, 320, 3), 120, np.uint8)
    cv2.circle(img, centre, 45, (30, 30, 200), -1)
    found = TargetDetector(TargetConfig(colours=[_red_ball_class()], shape="round")).detect(img)
    assert len(found) == 1, cut


def test_a_cut_shape_is_held_to_the_side_the_cut_cannot_explain():
    import cv2
    import numpy as np

    det = TargetDetector(TargetConfig(colours=[_red_ball_class()], shape="round"))
    img = np.full((240, 320, 3), 120, np.uint8)
    cv2.ellipse(img, (160, 240), (15, 60), 0, 0, 360, (30, 30, 200), -1)  # tall, on the bottom edge
    assert det.detect(img) == []
    img = np.full((240, 320, 3), 120, np.uint8)
    cv2.ellipse(img, (160, 120), (60, 20), 0, 0, 360, (30, 30, 200), -1)  # wide, uncut
    assert det.detect(img) == []
