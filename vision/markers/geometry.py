"""Seed 004's geometric likelihood of a pair of strip blobs (section 5.4.2, Figure 11).

Both blobs must look alike (height, width, angle to the image's horizontal),
and sit where a marker's strips sit, measured in the blobs' own axes: a
collinear pair (an up/down step) about two strip heights apart along the axis
and not offset across it; a side pair (a left/right step) level along the
axis and at most about one height apart across it.
"""

from __future__ import annotations

import math

from vision.markers.model import DOWN, UP
from vision.markers.strips import StripBlob

# Tolerances (log ratio or fraction of a strip height, one sigma). Chosen for 2-6 px wide strips,
# where a blob's width is quantised to whole pixels and its length to about one pixel.
SIZE_SIGMA = 0.3
WIDTH_SIGMA = 0.6
ANGLE_SIGMA = 0.3  # rad
OFFSET_SIGMA = 0.3  # across-step offset, strip heights
SPACING_SIGMA = 0.4  # collinear spacing error, strip heights


def _g(x: float, sigma: float) -> float:
    r = x / sigma
    return math.exp(-0.5 * r * r)


def group_axis(blobs: list[StripBlob]) -> tuple[float, float]:
    """Mean long-axis direction of the blobs (angles mod pi averaged on the doubled circle)."""
    c = sum(math.cos(2 * b.angle) for b in blobs)
    s = sum(math.sin(2 * b.angle) for b in blobs)
    a = 0.5 * math.atan2(s, c)
    return math.cos(a), math.sin(a)


def in_axes(a: StripBlob, b: StripBlob, axis: tuple[float, float]) -> tuple[float, float]:
    """Displacement a->b as (right, up) in strip heights, for the `axis` taken as up (image y points down)."""
    ux, uy = axis
    rx, ry = -uy, ux
    dx, dy = b.cx - a.cx, b.cy - a.cy
    h = 0.5 * (a.length + b.length)
    return (dx * rx + dy * ry) / h, (dx * ux + dy * uy) / h


def similarity(a: StripBlob, b: StripBlob) -> float:
    d_angle = abs(a.angle - b.angle)
    d_angle = min(d_angle, math.pi - d_angle)
    return (_g(math.log(a.length / b.length), SIZE_SIGMA) * _g(math.log(a.width / b.width), WIDTH_SIGMA)
            * _g(d_angle, ANGLE_SIGMA))


def pair_likelihood(a: StripBlob, b: StripBlob, code: int, du: float, dv: float, side_spacing: float = 0.8) -> float:
    """Likelihood that a and b are two strips of one marker joined by the step `code`."""
    if code in (UP, DOWN):
        place = _g(du, OFFSET_SIGMA) * _g(abs(dv) - 2.0, SPACING_SIGMA)
    else:
        # Within one height across; the marker's own spacing is the most likely, and overlap impossible.
        off = abs(du)
        if off < 0.5 * (a.width + b.width) / (0.5 * (a.length + b.length)):
            return 0.0
        place = _g(dv, OFFSET_SIGMA) * (_g(off - side_spacing, 0.25) if off > side_spacing else 1.0)
    return similarity(a, b) * place
