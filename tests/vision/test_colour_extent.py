"""The colour extent (issue 11 item 4): the box scale that takes in the most pixels of the target's colours."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision.colour_extent import ColourExtent, extent_factors


def block(h: int, w: int, bw: float, bh: float, cx: float, cy: float, inside: float = 0.9,
          outside: float = 0.1) -> np.ndarray:
    """A likelihood map: `inside` over a bw x bh block centred at (cx, cy) (pixel centres), `outside`
    elsewhere; an edge pixel the block covers in part gets its share, so the block's area is exact."""

    def cover(n: int, c: float, size: float) -> np.ndarray:
        lo, hi = c + 0.5 - size / 2.0, c + 0.5 + size / 2.0  # pixel i spans [i, i + 1)
        i = np.arange(n, dtype=np.float64)
        return np.clip(np.minimum(i + 1.0, hi) - np.maximum(i, lo), 0.0, 1.0)

    share = np.outer(cover(h, cy, bh), cover(w, cx, bw))
    return (outside + (inside - outside) * share).astype(np.float32)


@settings(max_examples=60, deadline=None)
@given(scale=st.floats(0.6, 1.8), w=st.integers(8, 20), h=st.integers(8, 20),
       cx=st.floats(28.0, 36.0), cy=st.floats(28.0, 36.0))
def test_the_extent_is_the_scale_at_which_the_box_covers_the_block_of_target_colours(scale, w, h, cx, cy):
    lik = block(64, 64, scale * w, scale * h, cx, cy)
    got = ColourExtent((w, h)).measure(lik, (cx, cy))
    # within one step of the ladder (3.5 % apart) and a pixel of the block's sides (a pixel it covers in
    # part is averaged: one at even odds neither adds nor takes away, so a pixel's worth of scales tie)
    assert abs(math.log(got / scale)) <= math.log(2.0 ** (1 / 20)) + math.log(1.0 + 1.0 / (scale * min(w, h)))


def test_background_around_the_box_stops_it_and_a_ring_of_target_colours_grows_it():
    lik = block(64, 64, 16, 24, 31.5, 31.5)
    assert ColourExtent((16, 24)).measure(lik, (31.5, 31.5)) == pytest.approx(1.0, abs=0.04)
    grown = np.maximum(lik, block(64, 64, 24, 36, 31.5, 31.5, 0.7, 0.1))  # hair of the target's colours around
    assert ColourExtent((16, 24)).measure(grown, (31.5, 31.5)) == pytest.approx(1.5, abs=0.06)


def test_no_pixel_of_the_target_colours_is_no_measurement_and_a_bad_map_is_named():
    assert math.isnan(ColourExtent((10, 10)).measure(np.full((40, 40), 0.2, np.float32), (20.0, 20.0)))
    with pytest.raises(ValueError, match="2-D likelihood map"):
        ColourExtent((10, 10)).measure(np.zeros((4, 4, 3), np.float32), (2.0, 2.0))
    with pytest.raises(ValueError, match="positive box size"):
        ColourExtent((0, 10))
    with pytest.raises(ValueError, match="0 < lo < 1 < hi"):
        extent_factors(1.2, 2.0)


def test_a_box_reaching_beyond_the_map_counts_only_what_lies_inside():
    lik = np.full((30, 30), 0.9, np.float32)  # target colours everywhere: the largest box that fits wins
    got = ColourExtent((10, 10)).measure(lik, (14.5, 14.5))
    assert got == pytest.approx(2.0)  # the ladder's top: 20 px a side, all inside the 30 px map
    near_edge = ColourExtent((10, 10)).measure(block(30, 30, 10, 10, 4.5, 14.5), (4.5, 14.5))
    assert near_edge == pytest.approx(1.0, abs=0.05)  # the part beyond the left edge neither helps nor hurts
