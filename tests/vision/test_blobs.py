"""Blobs: statistics of known shapes, filters, search windows, motion-style `within` masks."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.errors import ConfigError
from core.schema import load
from vision.blobs import BlobFilterConfig, ColourBlobDetector, find_blobs
from vision.colour import ColourClassConfig
from vision.filters import FilterConfig
from vision.types import Rect

RED = ColourClassConfig("red", "hsv", [178.0, 220.0, 220.0], [8.0, 70.0, 70.0], [8.0, 70.0, 70.0])
BLUE = ColourClassConfig("blue", "lab", [82.0, 207.0, 20.0], [30.0, 25.0, 25.0], [30.0, 25.0, 25.0])


def _scene(noise: float = 5.0, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((240, 320, 3), (70, 150, 80), np.float64)
    cv2.circle(img, (100, 80), 30, (20, 20, 210), -1)  # red disc, r = 30
    cv2.rectangle(img, (200, 150), (279, 189), (230, 30, 10), -1)  # blue 80 x 40 bar
    cv2.circle(img, (260, 50), 4, (20, 20, 210), -1)  # a small red dot
    img += rng.normal(0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def test_disc_and_bar_statistics():
    dets = ColourBlobDetector([RED, BLUE], blobs=BlobFilterConfig(min_area=100)).detect(_scene())
    by = {d.label: d for d in dets}
    assert set(by) == {"red", "blue"}  # the dot is below min_area
    disc, bar = by["red"], by["blue"]
    assert disc.centroid == pytest.approx((100, 80), abs=0.3)
    assert disc.area == pytest.approx(math.pi * 30 ** 2, rel=0.03)
    assert disc.box == Rect(70, 50, 61, 61)
    assert disc.fill == pytest.approx(math.pi / 4, abs=0.03)
    assert disc.circularity > 0.93
    assert bar.box == Rect(200, 150, 80, 40) and bar.area == 3200
    assert bar.aspect == pytest.approx(2.0) and bar.fill == pytest.approx(1.0)
    assert bar.circularity == pytest.approx(4 * math.pi * 3200 / (2 * 120) ** 2, rel=0.02)  # 4 pi A / P^2
    assert abs(bar.orientation) < 0.01


@pytest.mark.parametrize("deg", [-60, -30, 0, 25, 45, 80])
def test_orientation_follows_the_principal_axis(deg):
    m = np.zeros((200, 200), np.uint8)
    cv2.ellipse(m, (100, 100), (60, 15), deg, 0, 360, 255, -1)  # cv2 angle: from +x toward +y, like ours
    (d,) = find_blobs(m)
    assert math.degrees(d.orientation) == pytest.approx(deg, abs=1.0)
    assert d.circularity < 0.6


def test_filters_drop_by_area_aspect_fill_and_circularity():
    img = _scene()
    def labels(**kw):
        return sorted(d.label + str(int(d.area > 100)) for d in ColourBlobDetector([RED, BLUE], blobs=BlobFilterConfig(**kw)).detect(img))
    assert labels(min_area=10) == ["blue1", "red0", "red1"]
    assert labels(min_area=10, max_area=3000) == ["red0", "red1"]  # the disc is ~2827 px, the bar 3200
    assert labels(min_area=10, max_aspect=1.5) == ["red0", "red1"]
    assert labels(min_area=10, min_aspect=1.5) == ["blue1"]
    assert labels(min_area=10, min_fill=0.9) == ["blue1"]
    assert labels(min_area=10, min_circularity=0.85) == ["red0", "red1"]
    assert labels(min_area=10, max_blobs=1) == ["blue1", "red1"]  # the larger red blob first


def test_bad_filter_config_is_named():
    with pytest.raises(ConfigError, match="max_area 10.0 is below min_area 20.0"):
        load(BlobFilterConfig, {"max_area": 10})
    with pytest.raises(ConfigError, match="connectivity"):
        load(BlobFilterConfig, {"connectivity": 6})


def test_window_gives_full_frame_coordinates_and_ignores_outside():
    img = _scene()
    det = ColourBlobDetector([RED, BLUE])
    full = {d.label: d for d in det.detect(img) if d.area > 100}
    inside = det.detect(img, Rect(60, 40, 90, 90))
    assert [d.label for d in inside] == ["red"]
    assert inside[0] == full["red"]
    cut = det.detect(img, Rect(100, 0, 200, 240))  # cuts the disc in half: the right half is found
    half = [d for d in cut if d.label == "red" and d.area > 100][0]
    assert half.box.x == 100 and half.area == pytest.approx(full["red"].area / 2, rel=0.05)
    assert det.detect(img, Rect(-50, -50, 10, 10)) == []


def test_within_mask_restricts_pixels():
    img = _scene()
    allowed = np.zeros(img.shape[:2], np.uint8)
    allowed[:, 200:] = 255
    dets = ColourBlobDetector([RED, BLUE], blobs=BlobFilterConfig(min_area=10)).detect(img, within=allowed)
    assert sorted(d.label for d in dets) == ["blue", "red"]  # the bar and the dot at x = 260
    assert all(d.box.x >= 200 for d in dets)
    with pytest.raises(ValueError, match="within"):
        ColourBlobDetector([RED]).detect(img, within=np.zeros((5, 5), np.uint8))


@settings(max_examples=50, deadline=None)
@given(x=st.integers(0, 150), y=st.integers(0, 100), w=st.integers(5, 60), h=st.integers(5, 60))
def test_any_rectangle_is_measured_exactly(x, y, w, h):
    m = np.zeros((160, 220), np.uint8)
    m[y:y + h, x:x + w] = 255
    (d,) = find_blobs(m, "r", origin=(7, 3), filt=BlobFilterConfig(min_area=1))
    assert d.box == Rect(x + 7, y + 3, w, h)
    assert d.area == w * h
    assert d.centroid == pytest.approx((x + 7 + (w - 1) / 2, y + 3 + (h - 1) / 2))
    assert d.aspect == pytest.approx(w / h) and d.fill == 1.0
    # P is the contour through the boundary pixels' centres plus pi (blobs.shape_of): a square reads ~pi/4
    assert d.circularity == pytest.approx(4 * math.pi * w * h / (2 * (w - 1) + 2 * (h - 1) + math.pi) ** 2)
    assert d.circularity < 0.86


def test_detector_reuses_its_buffers_after_warm_up():
    det = ColourBlobDetector([RED, BLUE])
    img = _scene()
    _, m1 = det.masks(img)
    a = m1["red"]
    _, m2 = det.masks(img)
    assert np.shares_memory(a, m2["red"])
    _, m3 = det.masks(img, Rect(0, 0, 100, 100))
    assert np.shares_memory(a, m3["red"])


def test_detect_allocates_no_full_frame_buffer_after_warm_up():
    import tracemalloc

    img = _scene()
    det = ColourBlobDetector([RED, BLUE], filters=FilterConfig(median=3, gaussian=3, open=3))
    lut = ColourBlobDetector([RED, BLUE], method="lut")
    for d in (det, lut):
        d.detect(img)
        d.detect(img, Rect(10, 10, 200, 200))
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    for d in (det, lut):
        d.detect(img)
        d.detect(img, Rect(10, 10, 200, 200))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak - base < 320 * 240  # one full-frame mask is 76800 B
