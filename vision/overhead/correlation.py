"""A small MOSSE correlation filter for car-sized patches, on OpenCV's DFT.

The same filter as vision/mosse.py (Bolme et al., CVPR 2010: log, zero
mean / unit norm, Hann window; H = A / B learnt at rate eta; the
peak-to-sidelobe ratio says whether the target is still there), but cut
down to what a fleet of small, fixed-size, square targets needs: no scale,
no affine pre-training, and cv2.dft / cv2.mulSpectrums instead of numpy's
FFT, whose per-call overhead (~60 us on this machine for a 36 x 36 patch,
three calls per car per frame) was most of the tracker's time with seven
cars.
"""

from __future__ import annotations

import cv2
import numpy as np

_EPS = 1e-5
_SIDELOBE_EXCLUDE = 5  # half-width of the 11x11 window around the peak left out of the sidelobe (Bolme et al.)


class CarFilter:
    """One car's filter. Positions are full-frame pixel coordinates of a grey image."""

    def __init__(self, gray: np.ndarray, centre: tuple[float, float], side: int,
                 sigma: float = 2.0, rate: float = 0.125) -> None:
        self.n = cv2.getOptimalDFTSize(max(16, side))
        self.rate = rate
        self.centre = centre
        self.psr = float("inf")
        self._hann = cv2.createHanningWindow((self.n, self.n), cv2.CV_32F)
        ys, xs = np.mgrid[0:self.n, 0:self.n]
        c = self.n // 2
        g = np.exp(-((xs - c) ** 2 + (ys - c) ** 2) / (2.0 * sigma ** 2)).astype(np.float32)
        self._G = cv2.dft(g, flags=cv2.DFT_COMPLEX_OUTPUT)
        F = self._spectrum(gray, centre)
        self._A = cv2.mulSpectrums(self._G, F, 0, conjB=True)
        self._B = cv2.mulSpectrums(F, F, 0, conjB=True)
        self._H = self._divide()

    def _spectrum(self, gray: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
        c = self.n // 2
        # getRectSubPix puts `centre` at ((n - 1) / 2); shift so it lands on index n // 2.
        off = c - (self.n - 1) / 2.0
        patch = cv2.getRectSubPix(gray, (self.n, self.n), (centre[0] - off, centre[1] - off), patchType=cv2.CV_32F)
        p = np.log1p(patch)
        mean, std = cv2.meanStdDev(p)
        p = (p - float(mean[0, 0])) * (1.0 / (float(std[0, 0]) + _EPS))
        return cv2.dft(p * self._hann, flags=cv2.DFT_COMPLEX_OUTPUT)

    def _divide(self) -> np.ndarray:
        # H = A / B with B real and non-negative: divide both parts by B's real part.
        b = self._B[..., 0] + _EPS
        return self._A / b[..., None]

    def track(self, gray: np.ndarray, guess: tuple[float, float]) -> tuple[tuple[float, float], float]:
        """Correlate at `guess`: the peak's full-frame position and its peak-to-sidelobe ratio."""
        F = self._spectrum(gray, guess)
        resp = cv2.idft(cv2.mulSpectrums(F, self._H, 0, conjB=False), flags=cv2.DFT_REAL_OUTPUT | cv2.DFT_SCALE)
        _, peak, _, (px, py) = cv2.minMaxLoc(resp)
        e = _SIDELOBE_EXCLUDE
        mask = np.full(resp.shape, 255, np.uint8)
        mask[max(0, py - e):py + e + 1, max(0, px - e):px + e + 1] = 0
        mean, std = cv2.meanStdDev(resp, mask=mask)
        self.psr = float((peak - mean[0, 0]) / (std[0, 0] + _EPS))
        c = self.n // 2
        return (guess[0] + px - c, guess[1] + py - c), self.psr

    def learn(self, gray: np.ndarray, centre: tuple[float, float]) -> None:
        """Running-average update at `centre` (the measured centroid, which undoes drift)."""
        self.centre = centre
        F = self._spectrum(gray, centre)
        eta = self.rate
        self._A = cv2.addWeighted(cv2.mulSpectrums(self._G, F, 0, conjB=True), eta, self._A, 1.0 - eta, 0.0)
        self._B = cv2.addWeighted(cv2.mulSpectrums(F, F, 0, conjB=True), eta, self._B, 1.0 - eta, 0.0)
        self._H = self._divide()
