"""Which way a car points (seed 003, section 4.2).

A car's outline is symmetric end for end, so its long axis gives the
heading only up to 180 degrees. Static orientation breaks the tie from one
frame: halve the car across its long axis and call the half with more dark
(windscreen) pixels the front. A black car's windscreen is only a little
darker than its body, so dark cars get CLAHE first (the seed's Figure 4.5)
to stretch the shades apart. "Dark" is decided per car by Otsu's split of
its own grey levels, so lighting and projected tint do not move it.

While a car moves, the heading comes from its motion: the axis direction
nearest the velocity (the seed's dynamic method, sharpened by the blob's
axis, which is exact per frame where the velocity lags in turns).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from vision.overhead.detect import Blob

_CLAHE = cv2.createCLAHE(clipLimit=3.0, tileGridSize=(1, 1))


def wrap(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def static_heading(gray: np.ndarray, blob: Blob, dark_car: float = 170.0) -> float:
    """Image-frame heading (rad, atan2(dy, dx) in pixels) of the car's front, from one frame."""
    x0, x1 = int(blob.xs.min()), int(blob.xs.max()) + 1
    y0, y1 = int(blob.ys.min()), int(blob.ys.max()) + 1
    roi = gray[y0:y1, x0:x1]
    g = roi[blob.ys - y0, blob.xs - x0]
    if np.median(g) < dark_car:
        roi = _CLAHE.apply(np.ascontiguousarray(roi))
        g = roi[blob.ys - y0, blob.xs - x0]
    level, _ = cv2.threshold(g.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    dark = g <= level
    along = (blob.xs - blob.cx) * math.cos(blob.axis) + (blob.ys - blob.cy) * math.sin(blob.axis)
    front = int(np.count_nonzero(dark & (along > 0)))
    back = int(np.count_nonzero(dark & (along < 0)))
    return wrap(blob.axis if front >= back else blob.axis + math.pi)


def nearest_direction(axis: float, reference: float) -> float:
    """The direction of `axis` (mod pi) closest to `reference`."""
    a = wrap(axis)
    b = wrap(axis + math.pi)
    return a if abs(wrap(a - reference)) <= abs(wrap(b - reference)) else b
