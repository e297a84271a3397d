"""Round targets in a colour mask: contour and Hough methods."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.errors import ConfigError
from core.schema import load
from vision.circles import CircleConfig, ColourCircleDetector, find_circles
from vision.colour import ColourClassConfig
from vision.types import Rect


def _disc(m: np.ndarray, cx: float, cy: float, r: float) -> None:
    yy, xx = np.mgrid[0:m.shape[0], 0:m.shape[1]]
    m[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = 255


@settings(max_examples=40, deadline=None)
@given(r=st.floats(5, 35), data=st.data())
def test_a_disc_anywhere_is_one_circle_with_its_centre_and_diameter(r, data):
    cx = data.draw(st.floats(r + 2, 320 - r - 3))
    cy = data.draw(st.floats(r + 2, 240 - r - 3))
    m = np.zeros((240, 320), np.uint8)
    _disc(m, cx, cy, r)
    (c,) = find_circles(m)
    assert c.centroid == pytest.approx((cx, cy), abs=0.1 + 1.5 / r)  # digitising a small disc shifts it a little
    assert abs(c.box.w - 2 * r) <= 1.0 and c.box.w == c.box.h
    assert c.box.centre == pytest.approx((cx, cy), abs=0.5 + 1.5 / r)
    assert c.score > 0.85


def test_squares_bars_and_specks_are_not_circles():
    m = np.zeros((240, 320), np.uint8)
    cv2.rectangle(m, (20, 20), (79, 79), 255, -1)  # square: roundness 2/pi = 0.64
    cv2.rectangle(m, (120, 20), (219, 49), 255, -1)  # bar
    m[200, 200] = 255  # speck below min_radius
    _disc(m, 250, 170, 25)
    (c,) = find_circles(m)
    assert c.centroid == pytest.approx((250, 170), abs=0.3)
    assert find_circles(m, CircleConfig(max_radius=20)) == []


def test_hough_finds_a_half_hidden_circle_that_the_contour_method_misses():
    m = np.zeros((240, 320), np.uint8)
    _disc(m, 160, 120, 40)
    m[:, 160 + 10:] = 0  # an occluder covers the right ~40 %
    assert find_circles(m) == []
    (c,) = find_circles(m, CircleConfig(method="hough", min_radius=20, max_radius=60))
    assert c.centroid == pytest.approx((160, 120), abs=3)
    assert c.box.w == pytest.approx(80, abs=6)


def test_colour_circle_detector_with_a_search_window_and_noise():
    rng = np.random.default_rng(5)
    img = np.full((240, 320, 3), (60, 140, 60), np.float64)
    cv2.circle(img, (80, 120), 30, (30, 30, 200), -1)
    cv2.circle(img, (240, 120), 30, (30, 30, 200), -1)
    img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)
    red = ColourClassConfig("red", "lab", [float(v) for v in cv2.cvtColor(np.uint8([[[30, 30, 200]]]), cv2.COLOR_BGR2Lab)[0, 0]],
                            [40.0, 25.0, 25.0], [40.0, 25.0, 25.0])
    det = ColourCircleDetector([red])
    assert sorted(round(c.centroid[0]) for c in det.detect(img)) == [80, 240]
    (c,) = det.detect(img, Rect(180, 60, 120, 120))
    assert c.label == "red" and c.centroid == pytest.approx((240, 120), abs=0.5)


def test_bad_circle_config_is_named():
    with pytest.raises(ConfigError, match="max_radius 3.0 is below min_radius 4.0"):
        load(CircleConfig, {"max_radius": 3})
    with pytest.raises(ConfigError, match="method"):
        load(CircleConfig, {"method": "ransac"})
