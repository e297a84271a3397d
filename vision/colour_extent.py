"""How far the target's colours reach round its centre: a size measurement from the colour likelihood.

Why (issue 11 item 4): the DSST scale filter measures how the target's
*appearance* grows or shrinks against what it learnt, so a change of the
target's outline that is not a zoom (a girl turning away: the back of her
head, all hair, is a third wider than her face was) leaves it at the old
size, and the box, still centred on her head, falls below IoU 0.5 with the
truth. The colour likelihood (P(object | colour), vision.colour_model) sees
the hair as hers. Like DAT (Possegger, Mauthner and Bischof, CVPR 2015),
which sizes its box by where the object likelihood ends, this module finds
the box scale, at the model's aspect and centre, that takes in the most
pixels more likely object than background: the one maximising
sum(P(object | colour) - 1/2) over the box. A pixel above even odds adds to
the sum, one below takes away, so the box grows while the ring it gains is
mostly target-coloured and stops where the background begins.

One integral image of the window and a few dozen box sums (bilinear in the
integral image, so the scale is not stuck to whole pixels): tens of
microseconds on the tracker's 64 px template.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

EVEN_ODDS = 0.5  # P(object | colour) above this: the pixel is more likely the target's than the background's


def extent_factors(lo: float = 0.5, hi: float = 2.0, n: int = 41) -> np.ndarray:
    """Box scales tried, geometric from `lo` to `hi` (41 from 0.5 to 2: 3.5 % apart)."""
    if not 0.0 < lo < 1.0 < hi or n < 3:
        raise ValueError(f"colour extent: expected 0 < lo < 1 < hi and n >= 3, got lo={lo}, hi={hi}, n={n}")
    return np.exp(np.linspace(math.log(lo), math.log(hi), n))


class ColourExtent:
    """The box scales of one target size: `measure` picks the one taking in the most likely-object pixels.

    The corner offsets of every scaled box are kept (they depend only on
    the size and the factors), so a measurement is one integral image and
    one bilinear lookup of all the corners (OpenCV's remap).
    """

    def __init__(self, size: tuple[float, float], factors: np.ndarray | None = None) -> None:
        w, h = float(size[0]), float(size[1])
        if not (w > 0 and h > 0):
            raise ValueError(f"colour extent: expected a positive box size (w, h px), got {size}")
        self.factors = np.asarray(extent_factors() if factors is None else factors, np.float32)
        hw, hh = np.float32(0.5 * w) * self.factors, np.float32(0.5 * h) * self.factors
        # the four corners of every box: (x1, y1), (x0, y1), (x1, y0), (x0, y0), as offsets from the centre
        self._dx = np.concatenate((hw, -hw, hw, -hw))[None, :]
        self._dy = np.concatenate((hh, hh, -hh, -hh))[None, :]

    def measure(self, likelihood: np.ndarray, centre: tuple[float, float]) -> float:
        """The factor by which the box centred at `centre` (x, y px) in the `likelihood` map (H, W,
        values 0..1) is scaled to take in the most pixels above even odds; nan when no box does (no
        pixel of the target's colours there: no measurement). Parts of a box beyond the map count
        nothing."""
        lik = np.asarray(likelihood, np.float32)
        if lik.ndim != 2 or lik.size == 0:
            raise ValueError(f"colour extent: expected a 2-D likelihood map, got shape {lik.shape}")
        h, w = lik.shape
        ii = cv2.integral(lik, sdepth=cv2.CV_32F)  # (h + 1, w + 1): corner (x, y) sums lik[:y, :x]
        # pixel centres -> integral-image corners (+0.5), clipped to the map
        xs = np.minimum(np.maximum(self._dx + np.float32(centre[0] + 0.5), 0.0), np.float32(w))
        ys = np.minimum(np.maximum(self._dy + np.float32(centre[1] + 0.5), 0.0), np.float32(h))
        n = self.factors.size
        c = cv2.remap(ii, xs, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).reshape(4, n)
        area = (xs[0, :n] - xs[0, n:2 * n]) * (ys[0, :n] - ys[0, 2 * n:3 * n])
        sums = c[0] - c[1] - c[2] + c[3] - np.float32(EVEN_ODDS) * area
        best = int(np.argmax(sums))
        return float(self.factors[best]) if sums[best] > 0.0 else math.nan
