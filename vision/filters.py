"""Noise filtering before and after segmentation: median + Gaussian on the image (seed 002), morphology on masks (seed 003).

Seed 002 smooths with a median (outliers from lighting and specks) then a
Gaussian; seed 003 closes holes in the thresholded mask with dilation and
closing. All optional (0 = off); kernel sizes in pixels, odd.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.schema import field_meta

log = logging.getLogger(__name__)


def _odd_or_zero(name: str, v: int) -> None:
    if v != 0 and (v < 3 or v % 2 == 0):
        raise ValueError(f"filter {name}: {v}, expected 0 (off) or an odd kernel size >= 3")


@dataclass
class FilterConfig:
    """Which filters run, with kernel sizes in pixels (0 = off)."""

    median: int = field(default=0, metadata=field_meta("median kernel on the image before segmentation (odd, 0 off)", "px", ge=0, le=31))
    gaussian: int = field(default=0, metadata=field_meta("Gaussian kernel on the image after the median (odd, 0 off)", "px", ge=0, le=31))
    gaussian_sigma: float = field(default=0.0, metadata=field_meta("Gaussian sigma; 0 derives it from the kernel size", "px", ge=0, le=20))
    open: int = field(default=0, metadata=field_meta("opening kernel on each mask: removes specks (odd, 0 off)", "px", ge=0, le=31))
    close: int = field(default=0, metadata=field_meta("closing kernel on each mask: fills holes (odd, 0 off)", "px", ge=0, le=31))
    dilate: int = field(default=0, metadata=field_meta("dilation kernel on each mask after open/close (odd, 0 off)", "px", ge=0, le=31))

    def __post_init__(self) -> None:
        for name in ("median", "gaussian", "open", "close", "dilate"):
            _odd_or_zero(name, getattr(self, name))

    @property
    def smooths_image(self) -> bool:
        return bool(self.median or self.gaussian)

    @property
    def cleans_mask(self) -> bool:
        return bool(self.open or self.close or self.dilate)


class Filters:
    """Applies a `FilterConfig`, keeping kernels and scratch buffers between frames."""

    def __init__(self, cfg: FilterConfig | None = None) -> None:
        self.cfg = cfg or FilterConfig()
        k = lambda n: cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (n, n)) if n else None  # noqa: E731
        self._open, self._close, self._dilate = k(self.cfg.open), k(self.cfg.close), k(self.cfg.dilate)
        self._buf: np.ndarray | None = None

    def smooth(self, image: np.ndarray) -> np.ndarray:
        """Median then Gaussian; returns `image` itself when both are off, else a scratch view valid until the next call."""
        c = self.cfg
        if not c.smooths_image:
            return image
        n = image.size
        if self._buf is None or self._buf.size < n:
            self._buf = np.empty(n, np.uint8)
        out = self._buf[:n].reshape(image.shape)
        src = image
        if c.median:
            cv2.medianBlur(src, c.median, dst=out)
            src = out
        if c.gaussian:
            cv2.GaussianBlur(src, (c.gaussian, c.gaussian), c.gaussian_sigma, dst=out)
        return out

    def clean(self, mask: np.ndarray) -> np.ndarray:
        """Open, close, dilate a binary mask in place (it is a scratch mask); returns it."""
        if self._open is not None:
            cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open, dst=mask)
        if self._close is not None:
            cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close, dst=mask)
        if self._dilate is not None:
            cv2.dilate(mask, self._dilate, dst=mask)
        return mask
