"""Car detection without hue or a known background (seed 003, section 4.1).

Under the projector a real object is brighter than any projected area (the
seed's property I: 110 was the lowest grey level at which no projection
shows), so one global threshold gives a mask of real objects whatever the
scene. Dilation and closing fill the windscreen hole; a blob filter on the
car's known area and length keeps car-shaped blobs (property II). Two or
more touching cars form a "superblob" of about n car areas: it is cut
perpendicular to its principal axis at its centroid, and each part that is
still several cars' worth is cut again. When the tracker knows which cars
are in the superblob it splits it between their predicted centres instead
(each pixel to the nearest centre, refined by a few k-means steps), which is
the same straight cut placed where the tracks say the boundary is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np


@dataclass(frozen=True)
class CarSize:
    """The car's footprint in image pixels (the tracker derives it from metres through the homography)."""

    length: float
    width: float
    min_area: float = 0.5   # fraction of the nominal area a blob must have to be a car
    max_area: float = 1.6   # above this a blob is a superblob (or not a car)
    max_cars: int = 3       # a blob of more cars than this is not split (a hand, a projected glare...)

    edge: float = 1.5      # px the blur and threshold add around the body (a blob's area is (L + e)(W + e))

    @property
    def area(self) -> float:
        return (self.length + self.edge) * (self.width + self.edge)


@dataclass
class Blob:
    """A car-sized region: centroid (px), area (px), principal axis angle (rad, mod pi), its pixels."""

    cx: float
    cy: float
    area: float
    axis: float
    length: float
    width: float
    xs: np.ndarray
    ys: np.ndarray
    split: bool = False  # a part of a superblob (its shape and orientation are less reliable)

    @property
    def centre(self) -> tuple[float, float]:
        return self.cx, self.cy


def threshold(gray: np.ndarray, level: int) -> np.ndarray:
    """Binary mask (0/255) of pixels brighter than `level`: real objects under the projector."""
    _, mask = cv2.threshold(gray, level, 255, cv2.THRESH_BINARY)
    return mask


_KERNELS: dict[int, np.ndarray] = {}


def _kernel(size: int) -> np.ndarray:
    if size not in _KERNELS:
        _KERNELS[size] = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return _KERNELS[size]


def fill(mask: np.ndarray, dilate: int = 0, close: int = 5) -> np.ndarray:
    """Dilate `dilate` times (3x3) then close with a `close`-pixel ellipse: fills the windscreen hole."""
    out = mask
    if dilate > 0:
        out = cv2.dilate(out, _kernel(3), iterations=dilate, borderType=cv2.BORDER_REPLICATE)
    if close > 1:
        # Replicate the window's edge: OpenCV's default border lets the erosion half of the closing
        # treat the outside as foreground (a blob near the edge grows to it), a zero border would
        # erode a blob the edge cuts.
        out = cv2.morphologyEx(out, cv2.MORPH_CLOSE, _kernel(close), borderType=cv2.BORDER_REPLICATE)
    return fill_holes(out)


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """Fill every enclosed hole (a windscreen closing left open at some angle would pull the centroid back).

    Flood the background from a one-pixel frame around the mask; whatever the
    flood does not reach and is not foreground is a hole.
    """
    h, w = mask.shape[:2]
    pad = np.zeros((h + 2, w + 2), np.uint8)
    pad[1:-1, 1:-1] = mask
    flood = np.zeros((h + 4, w + 4), np.uint8)
    cv2.floodFill(pad, flood, (0, 0), 255)
    holes = pad[1:-1, 1:-1] == 0
    return np.where(holes, np.uint8(255), mask)


def make_blob(xs: np.ndarray, ys: np.ndarray, split: bool = False) -> Blob:
    """Centroid, area and principal axis of a set of pixels (second moments)."""
    fx = xs.astype(np.float64)
    fy = ys.astype(np.float64)
    cx, cy = fx.mean(), fy.mean()
    dx, dy = fx - cx, fy - cy
    mu20, mu02, mu11 = (dx * dx).mean(), (dy * dy).mean(), (dx * dy).mean()
    axis = 0.5 * np.arctan2(2.0 * mu11, mu20 - mu02)
    common = np.sqrt(max(0.0, ((mu20 - mu02) / 2.0) ** 2 + mu11 ** 2))
    l1 = (mu20 + mu02) / 2.0 + common
    l2 = max(0.0, (mu20 + mu02) / 2.0 - common)
    # A uniform rectangle of side s has variance s^2 / 12 along it.
    return Blob(float(cx), float(cy), float(xs.size), float(axis), float(np.sqrt(12.0 * l1)),
                float(np.sqrt(12.0 * l2)), xs, ys, split)


def cut(xs: np.ndarray, ys: np.ndarray, n: int, size: CarSize | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """The seed's superblob division: a cut perpendicular to the fitted line at the centroid, repeated.

    For three or more the area says where: the cut leaves n // 2 cars' worth
    of pixels on one side, and each side is cut again until every part is one
    car (two cars: the centroid, as the seed draws it). Two cars side
    by side make a blob whose fitted line runs across them, so when the car's
    size is known the cut along the line is tried too and the one whose
    halves look more like cars (length and width) wins.
    """
    if n <= 1 or xs.size < 2:
        return [(xs, ys)]
    b = make_blob(xs, ys)
    options = [b.axis] if size is None or n != 2 else [b.axis, b.axis + np.pi / 2.0]
    best: list[tuple[np.ndarray, np.ndarray]] = []
    best_score = np.inf
    k = n // 2
    for axis in options:
        along = (xs - b.cx) * np.cos(axis) + (ys - b.cy) * np.sin(axis)
        at = 0.0 if n == 2 else float(np.quantile(along, k / n))
        halves = [(xs[sel], ys[sel]) for sel in (along < at, along >= at)]
        if any(h[0].size < 2 for h in halves):
            continue
        score = 0.0
        if size is not None:
            for hx, hy in halves:
                p = make_blob(hx, hy)
                score += abs(p.length - size.length) / size.length + abs(p.width - size.width) / size.width
        if score < best_score:
            best, best_score = halves, score
    if not best:
        return [(xs, ys)]
    return cut(*best[0], k, size) + cut(*best[1], n - k, size)


def split_by_centres(xs: np.ndarray, ys: np.ndarray, centres: Sequence[tuple[float, float]],
                     steps: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split pixels between known car centres: nearest centre, then a few k-means steps.

    Between two equal touching cars the nearest-centre boundary is the
    perpendicular bisector of their centres, i.e. the seed's straight cut
    placed by the tracks rather than by the blob's own shape.
    """
    c = np.asarray(centres, dtype=np.float64)
    pts = np.stack([xs, ys], axis=1).astype(np.float64)
    label = np.zeros(xs.size, dtype=np.intp)
    for _ in range(steps):
        d = ((pts[:, None, :] - c[None, :, :]) ** 2).sum(axis=2)
        label = d.argmin(axis=1)
        for k in range(len(c)):
            sel = label == k
            if sel.any():
                c[k] = pts[sel].mean(axis=0)
    return [(xs[label == k], ys[label == k]) for k in range(len(c))]


def blobs(mask: np.ndarray, size: CarSize, offset: tuple[int, int] = (0, 0),
          centres: Sequence[tuple[float, float]] = (), skip_border: bool = False) -> list[Blob]:
    """Car blobs in a filled mask (or a window of one at `offset`), superblobs split.

    `centres` are predicted car centres (full-frame px): a superblob holding
    as many of them as its area says cars is split between them; otherwise by
    the seed's cut. With `skip_border`, components touching the window's edge
    are ignored (they belong to something mostly outside the window).
    """
    n_lab, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    h, w = mask.shape[:2]
    ox, oy = offset
    out: list[Blob] = []
    amin = size.min_area * size.area
    for lab in range(1, n_lab):
        x, y, bw, bh, area = (int(v) for v in stats[lab])
        if area < amin:
            continue
        if skip_border and (x == 0 or y == 0 or x + bw >= w or y + bh >= h):
            continue
        n = int(round(area / size.area))
        if area > size.max_area * size.area and n < 2:
            n = 2
        if n > size.max_cars:
            continue
        sub = labels[y:y + bh, x:x + bw] == lab
        ys, xs = np.nonzero(sub)
        xs = xs + (x + ox)
        ys = ys + (y + oy)
        if n <= 1:
            b = make_blob(xs, ys)
            if b.length <= 1.6 * size.length:
                out.append(b)
            continue
        inside = [c for c in centres if x + ox - 2 <= c[0] <= x + ox + bw + 2 and y + oy - 2 <= c[1] <= y + oy + bh + 2]
        parts = split_by_centres(xs, ys, inside) if len(inside) == n else cut(xs, ys, n, size)
        for pxs, pys in parts:
            if pxs.size >= amin:
                out.append(make_blob(pxs, pys, split=True))
    return out


def detect(gray: np.ndarray, level: int, size: CarSize, dilate: int = 0, close: int = 5) -> list[Blob]:
    """Full-frame detection: threshold, fill, blob filter, superblob split (identification, re-detection)."""
    return blobs(fill(threshold(gray, level), dilate, close), size)


def refine(gray: np.ndarray, blob: Blob, level: int, soft: float = 25.0) -> tuple[float, float]:
    """Sub-pixel centroid: the blob's edge pixels weighted by how far above the background they are.

    A binary mask's centroid jumps as sensor noise flips edge pixels across
    the threshold; weighting a one-pixel band either side of the edge by a
    ramp of the grey level (0 at `level - soft`, 1 at `level + soft`) makes
    the centroid move smoothly with the car instead. Interior pixels (the
    filled windscreen too) weigh 1.
    """
    h, w = gray.shape[:2]
    x0, y0 = max(0, int(blob.xs.min()) - 1), max(0, int(blob.ys.min()) - 1)
    x1, y1 = min(w, int(blob.xs.max()) + 2), min(h, int(blob.ys.max()) + 2)
    m = np.zeros((y1 - y0, x1 - x0), np.uint8)
    m[blob.ys - y0, blob.xs - x0] = 1
    inner = cv2.erode(m, _kernel(3))
    outer = cv2.dilate(m, _kernel(3))
    g = gray[y0:y1, x0:x1].astype(np.float32)
    wt = np.clip((g - (level - soft)) * (0.5 / soft), 0.0, 1.0)
    wt = np.where(inner > 0, 1.0, np.where(outer > 0, wt, 0.0))
    total = float(wt.sum())
    if total <= 0.0:
        return blob.cx, blob.cy
    ys, xs = np.mgrid[y0:y1, x0:x1]
    return float((wt * xs).sum() / total), float((wt * ys).sum() / total)
