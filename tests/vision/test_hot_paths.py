"""The tracker's hot code in its fast forms gives what the plain forms give (issue 11: the step was made
cheaper without changing its outputs). Each reference here is the direct definition, written out slowly."""

from __future__ import annotations

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vision import colour_model as cm
from vision.cf_features import CHANNELS, crop_resize, hog_cells

BINS3 = cm.BINS ** 3


def near_reference(seen: np.ndarray) -> np.ndarray:
    """Every joint bin within one bin of a seen one in each of B, G and R (a 3x3x3 neighbourhood)."""
    s = seen.reshape(cm.BINS, cm.BINS, cm.BINS)
    out = np.zeros_like(s)
    for b, g, r in zip(*np.nonzero(s)):
        out[max(0, b - 1):b + 2, max(0, g - 1):g + 2, max(0, r - 1):r + 2] = True
    return out.ravel()


@settings(max_examples=60, deadline=None)
@given(arrays(bool, BINS3, elements=st.booleans(), fill=st.just(False)))
def test_near_is_the_3x3x3_neighbourhood_of_the_seen_bins(seen):
    assert np.array_equal(cm._near(seen), near_reference(seen))


def test_near_does_not_wrap_across_a_channel_end():
    seen = np.zeros(BINS3, bool)
    seen[(0 * cm.BINS + cm.BINS - 1) * cm.BINS + cm.BINS - 1] = True  # B 0, G 15, R 15
    got = cm._near(seen).reshape(cm.BINS, cm.BINS, cm.BINS)
    assert got.sum() == 8 and not got[0, 0].any() and not got[:, :, 0].any()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(1, 40), st.integers(1, 40))
def test_hists_count_the_bins_under_each_mask_even_where_they_overlap(seed, h, w):
    rng = np.random.default_rng(seed)
    patch = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    fg, bg = rng.random((h, w)) < 0.4, rng.random((h, w)) < 0.7
    got_fg, got_bg = cm._hists(cm.bin_index(patch), fg, bg)
    for mask, got in ((fg, got_fg), (bg, got_bg)):
        want = np.zeros(BINS3)
        for b, g, r in patch[mask] >> 4:
            want[(int(b) * cm.BINS + int(g)) * cm.BINS + int(r)] += 1
        want /= max(1.0, want.sum())
        assert got.dtype == np.float32 and np.allclose(got, want, rtol=1e-6, atol=0)


def crop_resize_reference(image: np.ndarray, cx: float, cy: float, w: float, h: float, out_w: int,
                          out_h: int) -> np.ndarray:
    """crop_resize's definition: the region (edge pixels replicated beyond the image), halved by 3-channel
    Gaussian pyramid steps while more than 2:1 is left, then resized (by area if still more than 2:1)."""
    H, W = image.shape[:2]
    w, h = max(1.0, w), max(1.0, h)
    x0, y0 = int(round(cx - (w - 1) / 2.0)), int(round(cy - (h - 1) / 2.0))
    x1, y1 = x0 + max(1, int(round(w))), y0 + max(1, int(round(h)))
    ys = np.clip(np.arange(y0, y1), 0, H - 1)
    xs = np.clip(np.arange(x0, x1), 0, W - 1)
    if x1 <= 0 or y1 <= 0 or x0 >= W or y0 >= H:  # wholly outside: the nearest pixel
        reg = image[min(max(int(round(cy)), 0), H - 1), min(max(int(round(cx)), 0), W - 1)][None, None]
    else:
        reg = image[ys][:, xs]
    while reg.shape[1] > 2 * out_w and reg.shape[0] > 2 * out_h:
        reg = cv2.pyrDown(reg)
    big = reg.shape[1] > 2 * out_w or reg.shape[0] > 2 * out_h
    return cv2.resize(reg, (out_w, out_h), interpolation=cv2.INTER_AREA if big else cv2.INTER_LINEAR)


@settings(max_examples=60, deadline=None)
@given(st.floats(-80, 400), st.floats(-80, 300), st.floats(1, 700), st.floats(1, 700), st.integers(8, 72),
       st.integers(8, 72), st.integers(0, 2 ** 31 - 1))
def test_crop_resize_gives_the_bytes_of_its_definition(cx, cy, w, h, out_w, out_h, seed):
    rng = np.random.default_rng(seed)
    img = cv2.resize(rng.integers(0, 256, (31, 41, 3), dtype=np.uint8), (321, 241), interpolation=cv2.INTER_CUBIC)
    got = crop_resize(img, cx, cy, w, h, out_w, out_h)
    assert np.array_equal(got, crop_resize_reference(img, cx, cy, w, h, out_w, out_h))


def hog_reference(stack: np.ndarray, cell: int) -> np.ndarray:
    """HOG-like cells by their definition, pixel by pixel: central differences (0 on the border), the
    unsigned angle's magnitude split linearly between its two nearest of 9 bins, summed per cell, each
    cell over the root of its 3x3 cells' energy (the samples stacked top to bottom as one image, whose
    edge cells are replicated), clipped at 0.2 and scaled by 2.5, then the cell's mean grey less 0.5."""
    n, h, w = stack.shape
    hc, wc = h // cell, w // cell
    hist = np.zeros((n, hc, wc, 9))
    for i, g in enumerate(stack):
        for y in range(hc * cell):
            for x in range(wc * cell):
                gx = float(g[y, x + 1]) - float(g[y, x - 1]) if 0 < x < wc * cell - 1 else 0.0
                gy = float(g[y + 1, x]) - float(g[y - 1, x]) if 0 < y < hc * cell - 1 else 0.0
                pos = (np.arctan2(gy, gx) % (2 * np.pi)) * 9 / np.pi
                k = int(np.floor(pos))
                f = pos - k
                mag = np.hypot(gx, gy)
                hist[i, y // cell, x // cell, k % 9] += mag * (1 - f)
                hist[i, y // cell, x // cell, (k + 1) % 9] += mag * f
    energy = np.pad((hist ** 2).sum(axis=3).reshape(n * hc, wc), 1, mode="edge")
    block = sum(energy[dy:dy + n * hc, dx:dx + wc] for dy in range(3) for dx in range(3)).reshape(n, hc, wc)
    norm = np.minimum(hist / np.sqrt(block + 1e-4)[..., None], 0.2) * 2.5
    means = stack[:, :hc * cell, :wc * cell].reshape(n, hc, cell, wc, cell).mean(axis=(2, 4)) - 0.5
    return np.concatenate([norm.transpose(0, 3, 1, 2), means[:, None]], axis=1)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(3, 6), st.integers(3, 6), st.integers(0, 3), st.integers(1, 3))
def test_hog_cells_are_their_definition_one_patch_or_a_stack(seed, hc, wc, extra, n):
    rng = np.random.default_rng(seed)
    h, w = hc * 4 + extra, wc * 4 + (3 - extra)  # a ragged edge beyond the last whole cell is dropped
    stack = cv2.GaussianBlur(rng.random((n * h, w)).astype(np.float32), (3, 3), 0.8).reshape(n, h, w)
    got = hog_cells(stack if n > 1 else stack[0], 4)
    assert got.shape == (n, CHANNELS, hc, wc) and got.dtype == np.float32
    # OpenCV's angles are good to about 0.3 degrees: a sixtieth of a bin's share either way
    assert np.allclose(got, hog_reference(stack, 4), atol=0.02, rtol=0)


@settings(max_examples=40, deadline=None)
@given(st.floats(1e-3, 0.5), st.floats(0.1, 50.0), st.integers(0, 2 ** 31 - 1))
def test_kalman_prediction_is_f_p_ft_plus_q(dt, noise, seed):
    from vision.config import KalmanConfig, WindowConfig
    from vision.kalman import KalmanTrack
    from vision.types import Detection, Rect

    rng = np.random.default_rng(seed)
    tr = KalmanTrack(1, Detection(box=Rect(0, 0, 9, 9), centroid=(4.0, 4.0), area=81.0), 0.0, 320, 240,
                     WindowConfig(), KalmanConfig(process_noise=noise))
    a = rng.normal(size=(4, 4))
    tr.P = a @ a.T + np.eye(4)  # any covariance
    tr.x = rng.normal(size=4) * 10
    P, x = tr.P.copy(), tr.x.copy()
    tr.predict(dt)
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    q = noise ** 2
    Q = np.zeros((4, 4))
    Q[[0, 1], [0, 1]] = q * dt ** 4 / 4
    Q[[0, 1, 2, 3], [2, 3, 0, 1]] = q * dt ** 3 / 2
    Q[[2, 3], [2, 3]] = q * dt ** 2
    assert np.allclose(tr.P, F @ P @ F.T + Q, rtol=1e-12, atol=1e-12)
    assert np.allclose(tr.x, F @ x, rtol=1e-12, atol=1e-12)
