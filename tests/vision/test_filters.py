"""Median + Gaussian smoothing (seed 002) and mask morphology (seed 003)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.errors import ConfigError
from core.schema import load
from vision.blobs import BlobFilterConfig, find_blobs
from vision.colour import ColourClassConfig, ColourSegmenter
from vision.filters import FilterConfig, Filters


def _salted(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((80, 100, 3), (60, 160, 60), np.uint8)
    cv2.rectangle(img, (30, 20), (69, 59), (30, 30, 220), -1)
    ys, xs = rng.integers(0, 80, 300), rng.integers(0, 100, 300)
    img[ys, xs] = (30, 30, 220)  # red specks all over: lighting glints, seed 002's "unwanted particles"
    return img


def test_median_removes_specks_that_would_be_blobs():
    red = ColourClassConfig("red", "rgb", [220.0, 30.0, 30.0], [30.0] * 3, [30.0] * 3)
    seg = ColourSegmenter([red])
    every = BlobFilterConfig(min_area=1, max_blobs=1000)
    img = _salted(0)
    raw = find_blobs(seg.masks(img)[1]["red"], "red", filt=every)
    assert len(raw) > 100  # each speck is a blob
    _, masks = seg.masks(Filters(FilterConfig(median=5, gaussian=3)).smooth(img))
    clean = find_blobs(masks["red"], "red", filt=every)
    assert len(clean) == 1
    assert 38 * 38 - 60 <= clean[0].area <= 40 * 40  # smoothing may eat the outermost ring of the edge
    assert abs(clean[0].centroid[0] - 49.5) < 1 and abs(clean[0].centroid[1] - 39.5) < 1


def test_open_removes_specks_close_fills_holes():
    m = np.zeros((60, 60), np.uint8)
    cv2.rectangle(m, (10, 10), (49, 49), 255, -1)
    m[30, 30] = 0  # pinhole
    m[2, 2] = 255  # speck
    out = Filters(FilterConfig(open=3, close=5)).clean(m.copy())
    assert out[2, 2] == 0 and out[30, 30] == 255
    assert out[11:49, 11:49].all()  # the elliptic kernel rounds the corners only
    dil = Filters(FilterConfig(dilate=5)).clean(m.copy())
    assert dil[8, 20] == 255 and dil[7, 20] == 0  # grown by 2 px


def test_smooth_is_a_no_op_when_off_and_reuses_its_buffer_when_on():
    img = _salted(1)
    assert Filters().smooth(img) is img
    f = Filters(FilterConfig(gaussian=5, gaussian_sigma=1.2))
    a = f.smooth(img)
    b = f.smooth(img[10:50, 10:60])  # a window: smaller, same buffer
    assert np.shares_memory(a, b)
    assert np.array_equal(b, cv2.GaussianBlur(np.ascontiguousarray(img[10:50, 10:60]), (5, 5), 1.2))


@settings(max_examples=40, deadline=None)
@given(key=st.sampled_from(["median", "gaussian", "open", "close", "dilate"]), v=st.integers(-3, 40))
def test_kernel_sizes_must_be_zero_or_odd(key, v):
    ok = v == 0 or (v >= 3 and v % 2 == 1 and v <= 31)
    if ok:
        assert getattr(load(FilterConfig, {key: v}), key) == v
    else:
        with pytest.raises(ConfigError, match=key):
            load(FilterConfig, {key: v})
