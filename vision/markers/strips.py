"""Stage 1a of seed 004: colour filtering for the LED strips (HSV intervals) and each blob's shape.

A strip is a thin bright bar; its blob's aspect ratio (long side over short
side) is the strip's own (6 for the seed's strips, section 5.4.2), so an
aspect far from it (a round lamp, a smear of reflection) gets a likelihood
of zero and the blob is never considered again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

# HSV intervals in OpenCV's scale (H 0..179). Red wraps around 0, so it is two intervals.
DEFAULT_COLOURS: dict[str, tuple[tuple[tuple[int, int, int], tuple[int, int, int]], ...]] = {
    "R": (((0, 120, 120), (8, 255, 255)), ((172, 120, 120), (179, 255, 255))),
    "B": (((105, 120, 120), (130, 255, 255)),),
}


@dataclass(frozen=True)
class StripBlob:
    """One connected blob of a strip colour: centre, long/short side (px), long-axis angle (rad, mod pi)."""

    colour: str
    cx: float
    cy: float
    length: float
    width: float
    angle: float
    area: float
    shape_likelihood: float
    track_id: int = -1

    @property
    def axis(self) -> tuple[float, float]:
        """Unit vector along the long axis (one of its two senses)."""
        return math.cos(self.angle), math.sin(self.angle)


def shape_likelihood(length: float, width: float, aspect: float, sigma: float = 0.4) -> float:
    """How much a blob's aspect ratio looks like the strip's: 1 at `aspect`, 0 beyond about 2.4 sigma in log."""
    if width <= 0.0 or length <= 0.0:
        return 0.0
    r = math.log((length / width) / aspect) / sigma
    lik = math.exp(-0.5 * r * r)
    return lik if lik >= 0.05 else 0.0


def colour_masks(bgr: np.ndarray, colours=None) -> dict[str, np.ndarray]:
    """One binary mask per strip colour (HSV intervals)."""
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"expected a BGR image of shape (h, w, 3), got {bgr.shape}")
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    out = {}
    for name, intervals in (colours or DEFAULT_COLOURS).items():
        mask = None
        for lo, hi in intervals:
            m = cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
            mask = m if mask is None else cv2.bitwise_or(mask, m)
        out[name] = mask
    return out


def _blob(name: str, c: np.ndarray, aspect: float, min_area: float) -> StripBlob | None:
    (cx, cy), (w, h), ang = cv2.minAreaRect(c)
    # Thin blobs: the contour runs along pixel centres, so the rect misses one pixel of thickness.
    w, h = w + 1.0, h + 1.0
    if w * h < min_area:
        return None
    if w >= h:
        length, width, angle = w, h, math.radians(ang)
    else:
        length, width, angle = h, w, math.radians(ang + 90.0)
    angle = math.fmod(angle, math.pi)
    if angle < 0:
        angle += math.pi
    return StripBlob(name, float(cx), float(cy), float(length), float(width), angle, float(w * h),
                     shape_likelihood(length, width, aspect))


def find_strips(bgr: np.ndarray, aspect: float = 6.0, min_area: float = 4.0, colours=None) -> list[StripBlob]:
    """Every blob of a strip colour with its shape likelihood (zero-likelihood blobs included, for the record).

    Most of a frame is neither colour, so the saturated-and-bright pixels are found once (one
    threshold over the frame) and only the small windows around them are split by hue.
    """
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"expected a BGR image of shape (h, w, 3), got {bgr.shape}")
    colours = colours or DEFAULT_COLOURS
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    s_lo = min(lo[1] for iv in colours.values() for lo, _ in iv)
    v_lo = min(lo[2] for iv in colours.values() for lo, _ in iv)
    bright = cv2.inRange(hsv, np.array((0, s_lo, v_lo), np.uint8), np.array((179, 255, 255), np.uint8))
    blobs: list[StripBlob] = []
    outer, _ = cv2.findContours(bright, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    H, W = bright.shape
    for oc in outer:
        x, y, w, h = cv2.boundingRect(oc)
        if w * h < 2:
            continue
        x0, y0, x1, y1 = max(0, x - 1), max(0, y - 1), min(W, x + w + 1), min(H, y + h + 1)
        win = hsv[y0:y1, x0:x1]
        for name, intervals in colours.items():
            mask = None
            for lo, hi in intervals:
                m = cv2.inRange(win, np.array(lo, np.uint8), np.array(hi, np.uint8))
                mask = m if mask is None else cv2.bitwise_or(mask, m)
            if not mask.any():
                continue
            contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE, offset=(x0, y0))
            for c in contours:
                b = _blob(name, c, aspect, min_area)
                if b is not None:
                    blobs.append(b)
    return blobs
