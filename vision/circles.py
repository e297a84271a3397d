"""Round targets (seed 001 follows a 165 mm circle): circles found in a colour mask.

Two methods. ``contour`` (default, cheap): each blob's smallest enclosing
circle, kept when the blob fills enough of it (`min_roundness` = blob area /
circle area; a whole disc ~0.9-1, a square 0.64, a 2:1 bar 0.4). ``hough``:
OpenCV's gradient Hough transform on the smoothed mask, which also finds a
circle partly hidden behind an occluder, at several times the cost.

Each circle is a `Detection` whose box is the circle's bounding square
(so `box.w` is the diameter in pixels, for the distance model) and whose
centroid is the circle's centre; `score` is the roundness.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import cv2
import numpy as np

from core.schema import field_meta
from vision.blobs import BlobFilterConfig, ColourBlobDetector, find_blobs
from vision.colour import ColourClassConfig
from vision.filters import FilterConfig
from vision.types import Detection, Rect

log = logging.getLogger(__name__)


@dataclass
class CircleConfig:
    """Which round blobs count as circles."""

    method: Literal["contour", "hough"] = field(default="contour", metadata=field_meta("contour (fast) or hough (finds part-hidden circles)"))
    min_radius: float = field(default=4.0, metadata=field_meta("smallest circle radius", "px", ge=1))
    max_radius: float = field(default=0.0, metadata=field_meta("largest circle radius (0 = no limit)", "px", ge=0))
    min_roundness: float = field(default=0.75, metadata=field_meta("contour: blob area / enclosing circle area", "", ge=0, le=1))
    hough_votes: float = field(default=0.3, metadata=field_meta("hough: accumulator threshold as a share of pi x min_radius (lower finds more)", "", gt=0, le=2))
    max_circles: int = field(default=8, metadata=field_meta("at most this many circles per mask, largest first", "", ge=1, le=100))

    def __post_init__(self) -> None:
        if self.max_radius and self.max_radius < self.min_radius:
            raise ValueError(f"circles: max_radius {self.max_radius} is below min_radius {self.min_radius}")


def _circle_detection(cx: float, cy: float, r: float, area: float, label: str, score: float,
                      circularity: float) -> Detection:
    d = max(1, int(round(2 * r)))
    # Rect.centre is x + (w - 1) / 2 (pixel centres): place the square so that is the circle's centre.
    x0, y0 = int(round(cx - (d - 1) / 2.0)), int(round(cy - (d - 1) / 2.0))
    return Detection(box=Rect(x0, y0, d, d), centroid=(cx, cy), area=area, label=label,
                     fill=area / float(max(1, d * d)), aspect=1.0, orientation=0.0,
                     circularity=circularity, score=score)


def find_circles(mask: np.ndarray, cfg: CircleConfig | None = None, origin: tuple[int, int] = (0, 0),
                 label: str = "") -> list[Detection]:
    """Circles in a binary mask (full-frame px via `origin`), largest first."""
    c = cfg or CircleConfig()
    if mask.size == 0:
        return []
    if c.method == "hough":
        return _hough(mask, c, origin, label)
    min_area = max(1.0, c.min_roundness * math.pi * c.min_radius ** 2 * 0.8)
    ox, oy = origin
    out = []
    for b in find_blobs(mask, label, origin, BlobFilterConfig(min_area=min_area, max_blobs=4 * c.max_circles)):
        x, y = b.box.x - ox, b.box.y - oy
        crop = mask[y:y + b.box.h, x:x + b.box.w]
        pts = cv2.findNonZero(crop)
        if pts is None:
            continue
        # Pixel centres of a disc of radius R lie within R, the outermost ones almost at R: r ~ R.
        (ccx, ccy), r = cv2.minEnclosingCircle(pts)
        if r < c.min_radius or (c.max_radius and r > c.max_radius):
            continue
        roundness = min(1.0, b.area / (math.pi * r * r))
        if roundness < c.min_roundness:
            continue
        # Centre from moments (unbiased for a whole disc), radius from the enclosing circle.
        out.append(_circle_detection(b.centroid[0], b.centroid[1], r, b.area, label, roundness, b.circularity))
        if len(out) >= c.max_circles:
            break
    return out


def _hough(mask: np.ndarray, c: CircleConfig, origin: tuple[int, int], label: str) -> list[Detection]:
    h, w = mask.shape[:2]
    smooth = cv2.GaussianBlur(mask, (5, 5), 1.5)
    max_r = int(c.max_radius) if c.max_radius else max(h, w) // 2
    found = cv2.HoughCircles(smooth, cv2.HOUGH_GRADIENT, dp=1, minDist=max(2.0, 2 * c.min_radius),
                             param1=100, param2=max(5.0, c.hough_votes * math.pi * c.min_radius),
                             minRadius=int(c.min_radius), maxRadius=max_r)
    if found is None:
        return []
    ox, oy = origin
    out = []
    for cx, cy, r in sorted(found[0], key=lambda t: -t[2]):
        disc = np.zeros_like(mask)
        cv2.circle(disc, (int(round(cx)), int(round(cy))), int(round(r)), 255, -1)
        inside = cv2.countNonZero(cv2.bitwise_and(disc, mask))
        score = inside / max(1.0, float(cv2.countNonZero(disc)))
        if score < 0.5:  # a circle the accumulator made up out of edges: the mask does not fill it
            continue
        out.append(_circle_detection(float(cx) + ox, float(cy) + oy, float(r), float(inside), label, score, 1.0))
        if len(out) >= c.max_circles:
            break
    return out


class ColourCircleDetector:
    """Colour classes -> circles: the colour blob detector's masks, then `find_circles` on each."""

    def __init__(self, classes: Sequence[ColourClassConfig], circles: CircleConfig | None = None,
                 filters: FilterConfig | None = None) -> None:
        self.colour = ColourBlobDetector(classes, filters)
        self.cfg = circles or CircleConfig()

    def detect(self, image_bgr: np.ndarray, window: Rect | None = None) -> list[Detection]:
        win, masks = self.colour.masks(image_bgr, window)
        out: list[Detection] = []
        for name, m in masks.items():
            out.extend(find_circles(m, self.cfg, (win.x, win.y), name))
        return out
