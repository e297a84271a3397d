"""Colour classes: validation, the four spaces, hue wrap-around, LUT vs inRange agreement, search windows."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.errors import ConfigError
from core.schema import load
from vision.colour import ColourClassConfig, ColourSegmenter, channel_max, convert, space_channel_index
from vision.types import Rect


def _pixel_in(space: str, bgr: tuple[int, int, int]) -> list[float]:
    img = np.array([[bgr]], np.uint8)
    conv = convert(img, space)[0, 0]
    return [float(conv[i]) for i in space_channel_index(space)]


def test_config_loads_through_schema_and_names_bad_values():
    cls = load(ColourClassConfig, {"name": "ball", "space": "hsv", "centre": [5, 200, 200],
                                   "lower": [5, 60, 60], "upper": [5, 55, 55]})
    assert cls.space == "hsv" and cls.centre == [5.0, 200.0, 200.0]
    with pytest.raises(ConfigError, match="centre has 3 numbers, expected 2"):
        load(ColourClassConfig, {"name": "x", "space": "yuv", "centre": [1, 2, 3], "lower": [1, 1], "upper": [1, 1]})
    with pytest.raises(ConfigError, match=r"centre\[0\] \(H\) = 200.0, expected 0 <= H < 180"):
        load(ColourClassConfig, {"name": "x", "space": "hsv", "centre": [200, 2, 3]})
    with pytest.raises(ConfigError, match="lower.*expected a tolerance >= 0"):
        load(ColourClassConfig, {"name": "x", "centre": [1, 2, 3], "lower": [-1, 1, 1]})
    with pytest.raises(ConfigError, match="space"):
        load(ColourClassConfig, {"name": "x", "space": "xyz"})
    with pytest.raises(ValueError, match="duplicate"):
        ColourSegmenter([ColourClassConfig("a"), ColourClassConfig("a")])


@pytest.mark.parametrize("space", ["rgb", "lab", "yuv", "hsv"])
def test_each_space_finds_its_patch_and_not_the_background(space):
    img = np.full((60, 80, 3), (40, 120, 40), np.uint8)  # green background
    img[10:30, 20:50] = (30, 30, 220)  # red patch
    c = _pixel_in(space, (30, 30, 220))
    n = len(c)
    cls = ColourClassConfig("red", space, c, [10.0] * n, [10.0] * n)
    for method in ("inrange", "lut"):
        win, masks = ColourSegmenter([cls], method=method).masks(img)
        m = masks["red"]
        assert win == Rect(0, 0, 80, 60)
        assert np.count_nonzero(m) == 20 * 30
        assert m[10:30, 20:50].all()


def test_hue_wrap_class_at_178_matches_hue_2_and_not_hue_90():
    cls = ColourClassConfig("red", "hsv", [178.0, 200.0, 200.0], [5.0, 60.0, 60.0], [5.0, 60.0, 60.0])
    assert cls.contains([2, 200, 200]) and cls.contains([175, 200, 200])
    assert not cls.contains([8, 200, 200]) and not cls.contains([90, 200, 200])
    hsv = np.array([[[2, 200, 200], [178, 200, 200], [90, 200, 200], [172, 200, 200]]], np.uint8)
    img = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    back = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    for method in ("inrange", "lut"):
        _, masks = ColourSegmenter([cls], method=method).masks(img)
        expect = [cls.contains(p) for p in back[0]]
        assert list(masks["red"][0] > 0) == expect
        assert expect[0] and expect[1] and not expect[2]


@settings(max_examples=60, deadline=None)
@given(centre=st.floats(0, 179), lo=st.floats(0, 40), hi=st.floats(0, 40), hue=st.integers(0, 179))
def test_hue_membership_is_circular_distance(centre, lo, hi, hue):
    cls = ColourClassConfig("h", "hsv", [centre, 128.0, 128.0], [lo, 200.0, 200.0], [hi, 200.0, 200.0])
    # inside exactly when some copy of the hue, shifted by whole turns, lies in [centre - lo, centre + hi]
    expect = any(centre - lo - 1e-9 <= hue + 180 * k <= centre + hi + 1e-9 for k in (-1, 0, 1))
    assert cls.contains([hue, 128, 128]) == expect


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.integers(1, 10), space=st.sampled_from(["rgb", "lab", "yuv", "hsv"]))
def test_lut_and_inrange_agree_on_random_overlapping_classes(seed, n, space):
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    k = 2 if space == "yuv" else 3
    classes = []
    for i in range(n):
        centre = [float(rng.uniform(0, channel_max(space, j))) for j in range(k)]
        classes.append(ColourClassConfig(f"c{i}", space, centre, list(rng.uniform(0, 90, k)), list(rng.uniform(0, 90, k))))
    _, a = ColourSegmenter(classes, method="inrange").masks(img)
    a = {name: m.copy() for name, m in a.items()}
    _, b = ColourSegmenter(classes, method="lut").masks(img)
    conv = convert(img, space)
    for cls in classes:
        assert np.array_equal(a[cls.name] > 0, b[cls.name] > 0), cls
        # and both equal the per-pixel definition
        y, x = rng.integers(0, 24), rng.integers(0, 32)
        px = [conv[y, x, p] for p in space_channel_index(space)]
        assert (a[cls.name][y, x] > 0) == cls.contains(px)


def test_window_limits_the_work_and_keeps_buffers():
    img = np.zeros((100, 120, 3), np.uint8)
    img[10:20, 10:20] = (0, 0, 255)
    img[70:90, 80:100] = (0, 0, 255)
    cls = ColourClassConfig("red", "rgb", [255.0, 0.0, 0.0], [30.0] * 3, [30.0] * 3)
    seg = ColourSegmenter([cls])
    win, masks = seg.masks(img, Rect(60, 60, 100, 100))
    assert win == Rect(60, 60, 60, 40)
    assert masks["red"].shape == (40, 60)
    assert np.count_nonzero(masks["red"]) == 400  # only the second patch
    full_win, full = seg.masks(img)
    first = full["red"]
    _, again = seg.masks(img)
    assert np.shares_memory(first, again["red"])  # scratch reused, no new buffer
    win, masks = seg.masks(img, Rect(500, 500, 10, 10))
    assert win.empty and masks["red"].size == 0


def test_bad_image_is_named():
    seg = ColourSegmenter([ColourClassConfig("a")])
    with pytest.raises(ValueError, match="BGR uint8"):
        seg.masks(np.zeros((10, 10), np.uint8))
