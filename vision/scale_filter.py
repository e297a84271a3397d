"""A one-dimensional DSST scale filter (Danelljan, Häger, Shahbaz Khan, Felsberg, BMVC 2014).

Why a separate filter: searching the translation filter at several scales
multiplies its cost; DSST instead samples the target at `n` scales around
the current one (each resized to one small model size), stacks each
sample's HOG-like features as one column, and learns a correlation filter
along the scale axis only. Its peak is the scale change. Cost: n small
crops and one batched feature pass, whatever the image size.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from vision.cf_features import crop_resize, grey, hog_cells

_CELL = 4


class ScaleFilter:
    """Scale estimation for one target; `size` is the target's size (px) at the current scale."""

    def __init__(self, base_size: tuple[float, float], scales: int = 17, step: float = 1.03,
                 max_area: float = 256.0, lam: float = 1e-2, rate: float = 0.025) -> None:
        self.n = scales
        self.factors = step ** (np.arange(scales) - (scales - 1) / 2.0)
        w, h = base_size
        k = min(1.0, math.sqrt(max_area / max(1.0, w * h)))
        # model size in whole cells, at least two a side
        self.model = (max(2, int(round(w * k / _CELL))) * _CELL, max(2, int(round(h * k / _CELL))) * _CELL)
        self.lam = lam
        self.rate = rate
        self._hann = np.hanning(scales + 2)[1:-1].astype(np.float32)[:, None]
        sigma = math.sqrt(scales) / 4.0  # DSST's scale label width: 1/4 of sqrt(number of scales)
        i = np.arange(scales) - (scales - 1) // 2
        ys = np.exp(-0.5 * (i / sigma) ** 2)
        self._ysf = np.fft.fft(np.roll(ys, -((scales - 1) // 2))).astype(np.complex64)[:, None]  # as the features
        self._num: np.ndarray | None = None
        self._den: np.ndarray | None = None
        # The largest sample is cut once, at the model's resolution for that scale; every sample is then
        # one resampling of it (maps fixed for good: they depend only on the factors and the model size).
        mw, mh = self.model
        fmax = float(self.factors[-1])
        self._pre = (int(math.ceil(mw * fmax)), int(math.ceil(mh * fmax)))
        pw, ph = self._pre
        u = np.arange(mw, dtype=np.float32) - (mw - 1) / 2.0
        v = np.arange(mh, dtype=np.float32) - (mh - 1) / 2.0
        fx = (self.factors / fmax * pw / mw).astype(np.float32)[:, None, None]
        fy = (self.factors / fmax * ph / mh).astype(np.float32)[:, None, None]
        self._map_x = np.ascontiguousarray(np.broadcast_to((pw - 1) / 2.0 + u[None, None, :] * fx,
                                                           (scales, mh, mw)).reshape(scales * mh, mw))
        self._map_y = np.ascontiguousarray(np.broadcast_to((ph - 1) / 2.0 + v[None, :, None] * fy,
                                                           (scales, mh, mw)).reshape(scales * mh, mw))
        self.last_features: np.ndarray | None = None  # unwindowed, from the last estimate
        self._last_xsf: np.ndarray | None = None  # their windowed DFT, until the next learning step

    def features(self, image: np.ndarray, centre: tuple[float, float], size: tuple[float, float]) -> np.ndarray:
        """(scales, D) features of the samples at `centre`, sizes `size` times each factor (unwindowed)."""
        mw, mh = self.model
        pw, ph = self._pre
        fmax = float(self.factors[-1])
        pre = grey(crop_resize(image, centre[0], centre[1], size[0] * fmax, size[1] * fmax, pw, ph))
        stack = cv2.remap(pre, self._map_x, self._map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return hog_cells(stack.reshape(self.n, mh, mw), _CELL).reshape(self.n, -1)

    def learn(self, image: np.ndarray | None, centre: tuple[float, float], size: tuple[float, float],
              rate: float | None = None, shift: int | None = None) -> None:
        """Learn from the samples at `centre`/`size`; with `shift` (and image None), from the last
        estimate's samples rolled by that many scale steps (about what a new cut would give)."""
        if shift == 0 and self._last_xsf is not None:  # the estimate's own samples: their DFT is at hand
            xsf = self._last_xsf
        else:
            if shift is not None and self.last_features is not None:
                feats = np.roll(self.last_features, -shift, axis=0)
            else:
                assert image is not None
                feats = self.features(image, centre, size)
            xsf = _dft_scales(feats * self._hann)
        self._last_xsf = None
        num = self._ysf * np.conj(xsf)
        den = np.real(xsf * np.conj(xsf)).sum(axis=1)
        if self._num is None or self._den is None:
            self._num, self._den = num, den
            return
        r = self.rate if rate is None else rate
        self._num = (1.0 - r) * self._num + r * num
        self._den = (1.0 - r) * self._den + r * den

    def estimate(self, image: np.ndarray, centre: tuple[float, float], size: tuple[float, float]) -> tuple[float, int]:
        """The factor by which the target's size changed, and the scale steps it is (1.0, 0 untrained)."""
        if self._num is None or self._den is None:
            return 1.0, 0
        self.last_features = feats = self.features(image, centre, size)
        self._last_xsf = zsf = _dft_scales(feats * self._hann)
        resp = np.real(np.fft.ifft((self._num * zsf).sum(axis=1) / (self._den + self.lam)))
        best = int(np.argmax(resp))
        j = (best + (self.n - 1) // 2) % self.n
        return float(self.factors[j]), j - (self.n - 1) // 2


def _dft_scales(feats: np.ndarray) -> np.ndarray:
    """DFT of (scales, D) features along the scale axis, (scales, D) complex: OpenCV's row DFT on the
    transposed (D, scales) array, which is single-threaded and cheap for a short odd length."""
    rows = np.ascontiguousarray(feats.T, dtype=np.float32)
    out = cv2.dft(rows, flags=cv2.DFT_ROWS | cv2.DFT_COMPLEX_OUTPUT)
    return out.view(np.complex64)[..., 0].T
