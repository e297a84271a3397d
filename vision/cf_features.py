"""Features and patches for the correlation filters: a fixed-size window cut from the frame, and
HOG-like gradient-orientation cells plus a grey cell, on numpy only.

Why HOG-like and not raw grey: grey correlation (MOSSE) locks onto edges and
drifts with lighting; cell histograms of gradient orientation (Dalal and
Triggs, CVPR 2005; the CF in Staple uses 4 px cells) keep the shape and
forgive blur and brightness. Here: 9 unsigned orientation bins, each pixel's
gradient magnitude split linearly between its two nearest bins, summed per
cell, each cell normalised by the energy of its 3x3 neighbourhood and
clipped (as HOG's block normalisation does), plus the cell's mean grey
level. Every function accepts a batch (N, H, W) so the scale filter computes
its 17 patches in one pass.
"""

from __future__ import annotations

import cv2
import numpy as np

ORIENTATIONS = 9
CHANNELS = ORIENTATIONS + 1
_CLIP = 0.2  # HOG's clipping of normalised cell values (Dalal and Triggs use 0.2)
_EPS = 1e-4


def crop_resize(image: np.ndarray, cx: float, cy: float, w: float, h: float, out_w: int, out_h: int) -> np.ndarray:
    """The image region of size w x h centred at (cx, cy), resized to out_w x out_h.

    Cost depends only on the output size and the region (never on the
    frame's size): the region is a view of the frame, a border outside the
    image is replicated, and downscaling filters first (Gaussian pyramid
    halvings, then bilinear at 2:1 at most) so fine texture does not alias.
    """
    H, W = image.shape[:2]
    w, h = max(1.0, w), max(1.0, h)
    x0, y0 = int(round(cx - (w - 1) / 2.0)), int(round(cy - (h - 1) / 2.0))
    x1, y1 = x0 + max(1, int(round(w))), y0 + max(1, int(round(h)))
    cx0, cy0, cx1, cy1 = max(0, x0), max(0, y0), min(W, x1), min(H, y1)
    if cx1 <= cx0 or cy1 <= cy0:  # wholly outside: the nearest edge pixel, replicated
        px = min(max(int(round(cx)), 0), W - 1)
        py = min(max(int(round(cy)), 0), H - 1)
        reg = image[py:py + 1, px:px + 1]
    else:
        reg = image[cy0:cy1, cx0:cx1]
        if (cx0, cy0, cx1, cy1) != (x0, y0, x1, y1):
            reg = cv2.copyMakeBorder(reg, cy0 - y0, y1 - cy1, cx0 - x0, x1 - cx1, cv2.BORDER_REPLICATE)
    # Shrinking by more than 2:1: halved by Gaussian pyramid steps (cheap, and they filter out the detail
    # a bilinear step would alias) until at most 2:1 is left for the bilinear resize; a general area
    # resize of a large region cost 0.2 ms a frame
    if reg.shape[1] > 2 * out_w and reg.shape[0] > 2 * out_h:
        # halved as BGRA: OpenCV's 4-channel pyrDown has a vector path its 3-channel one lacks (a 186x209
        # region 46 us against 71 us, with the two conversions; the same bytes, tests/vision/test_hot_paths.py)
        bgr = reg.ndim == 3 and reg.shape[2] == 3
        if bgr:
            reg = cv2.cvtColor(reg, cv2.COLOR_BGR2BGRA)
        while reg.shape[1] > 2 * out_w and reg.shape[0] > 2 * out_h:
            reg = cv2.pyrDown(reg)
        if bgr:
            reg = cv2.cvtColor(reg, cv2.COLOR_BGRA2BGR)
    if reg.shape[1] > 2 * out_w or reg.shape[0] > 2 * out_h:  # a very long region: the rest by area
        return cv2.resize(reg, (out_w, out_h), interpolation=cv2.INTER_AREA)
    return cv2.resize(reg, (out_w, out_h), interpolation=cv2.INTER_LINEAR)


def grey(patch_bgr: np.ndarray) -> np.ndarray:
    """float32 grey in 0..1."""
    return cv2.cvtColor(patch_bgr, cv2.COLOR_BGR2GRAY).astype(np.float32) * (1.0 / 255.0)


_FOLD = np.arange(2 * ORIENTATIONS + 2, dtype=np.int32) % ORIENTATIONS  # sector (angle 2 pi is sector 18) to bin
_FOLD_NEXT = np.roll(_FOLD, -1)  # by sector: the bin of the sector above (a pixel's second bin)
_BIN_TABLES: dict[tuple[int, int, int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _bin_tables(n: int, h: int, w: int, cell: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For an (n, h, w) stack (cached per shape): each pixel's offset in the (n, CHANNELS, hc, wc) output
    (its sample's and its cell's), twice over (a pixel adds to two bins), and by sector the offsets of the
    two bins' planes."""
    key = (n, h, w, cell)
    got = _BIN_TABLES.get(key)
    if got is None:
        hc, wc = h // cell, w // cell
        one = ((np.arange(h) // cell)[:, None] * wc + (np.arange(w) // cell)[None, :]).astype(np.int32)
        base = (np.arange(n, dtype=np.int32)[:, None, None] * (CHANNELS * hc * wc) + one[None]).ravel()
        got = (np.concatenate([base, base]), (_FOLD * (hc * wc)).astype(np.int32),
               (_FOLD_NEXT * (hc * wc)).astype(np.int32))
        if len(_BIN_TABLES) > 64:
            _BIN_TABLES.clear()
        _BIN_TABLES[key] = got
    return got


def hog_cells(grey_batch: np.ndarray, cell: int) -> np.ndarray:
    """(N, H, W) grey in 0..1 -> (N, CHANNELS, H // cell, W // cell) float32 features."""
    g = np.asarray(grey_batch, np.float32)
    if g.ndim == 2:
        g = g[None]
    n, h, w = g.shape
    hc, wc = h // cell, w // cell
    h, w = hc * cell, wc * cell
    g = np.ascontiguousarray(g[:, :h, :w])
    grad = np.zeros((2, n, h, w), np.float32)  # x and y central differences, 0 on the border
    np.subtract(g[:, :, 2:], g[:, :, :-2], out=grad[0, :, :, 1:-1])
    np.subtract(g[:, 2:, :], g[:, :-2, :], out=grad[1, :, 1:-1, :])
    mag, ang = cv2.cartToPolar(grad[0].reshape(-1, w), grad[1].reshape(-1, w))
    del grad  # (temporaries freed as soon as done with: a scale batch is 17 patches)
    # unsigned orientation: 2 * ORIENTATIONS signed sectors folded in two; each pixel's magnitude split
    # linearly between its two nearest bins. Every pixel's two shares are counted into the output's
    # orientation planes in one weighted count (float32 all through: mixing in int32 would make numpy
    # work in float64)
    pos = ang.ravel()
    pos *= ORIENTATIONS / np.pi
    low = np.floor(pos)
    sector = low.astype(np.int32)
    pos -= low  # the fraction towards the next bin
    both, lo, hi = _bin_tables(n, h, w, cell)
    p = pos.size
    idx = np.empty(2 * p, np.int32)
    lo.take(sector, out=idx[:p], mode="clip")  # (sectors are 0..18: "clip" only skips the bounds check)
    hi.take(sector, out=idx[p:], mode="clip")
    idx += both
    shares = np.empty(2 * p, np.float32)
    m = mag.ravel()
    np.multiply(pos, m, out=shares[p:])  # the next bin's share of the magnitude
    np.subtract(m, shares[p:], out=shares[:p])  # this bin's
    del low, sector, mag, ang
    out = np.bincount(idx, shares, n * CHANNELS * hc * wc).astype(np.float32).reshape(n, CHANNELS, hc, wc)
    del idx, shares
    hist = out[:, :ORIENTATIONS]
    # block normalisation: each cell by the gradient energy of its 3x3 cell neighbourhood (one filter
    # over the stacked batch: the rows where two samples meet see a little of each other, the same way
    # every time)
    energy = np.einsum("nkyx,nkyx->nyx", hist, hist).reshape(n * hc, wc)
    block = cv2.boxFilter(energy, -1, (3, 3), normalize=False, borderType=cv2.BORDER_REPLICATE)
    block += _EPS
    cv2.sqrt(block, block)
    hist /= block.reshape(n, 1, hc, wc)
    np.minimum(hist, _CLIP, out=hist)
    hist *= 0.5 / _CLIP
    # cell means: an area resize by a whole factor averages each cell exactly (samples stacked as rows)
    grey_cells = cv2.resize(g.reshape(n * h, w), (wc, n * hc), interpolation=cv2.INTER_AREA).reshape(n, hc, wc)
    np.subtract(grey_cells, 0.5, out=out[:, ORIENTATIONS])
    return out
