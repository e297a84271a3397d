"""Connected components of a mask as `Detection`s, blob filters, and the colour blob detector.

Each blob carries its area (pixel count), centroid by moments (seed 002),
bounding box, fill ratio (area / box area), aspect (box w / h), orientation
of the principal axis (rad, from +x toward +y, i.e. clockwise on screen,
in (-pi/2, pi/2]) and circularity 4 pi A / P^2 (1 for an ideal disc, pi/4 for a
square; about 0.95 for a digitised disc, less for ragged or elongated shapes). Blob filters (seed 000's
"blobs below a minimal size are dropped", seed 003's shape filter) run on the
cheap statistics first, so moments and contours are computed only for
blobs that could pass.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import cv2
import numpy as np

from core.schema import field_meta
from vision.colour import ColourClassConfig, ColourSegmenter, _Scratch
from vision.filters import FilterConfig, Filters
from vision.types import Detection, Rect

log = logging.getLogger(__name__)


@dataclass
class BlobFilterConfig:
    """Which connected components count as blobs. 0 on a max_* key means no limit."""

    min_area: float = field(default=20.0, metadata=field_meta("smallest blob kept", "px^2", ge=1))
    max_area: float = field(default=0.0, metadata=field_meta("largest blob kept (0 = no limit)", "px^2", ge=0))
    min_aspect: float = field(default=0.0, metadata=field_meta("smallest box width / height kept", "", ge=0))
    max_aspect: float = field(default=0.0, metadata=field_meta("largest box width / height kept (0 = no limit)", "", ge=0))
    min_circularity: float = field(default=0.0, metadata=field_meta("smallest 4 pi A / P^2 kept (disc 0.93-0.99, square 0.79)", "", ge=0, le=1))
    min_fill: float = field(default=0.0, metadata=field_meta("smallest area / box area kept", "", ge=0, le=1))
    max_blobs: int = field(default=16, metadata=field_meta("at most this many blobs per mask, largest first", "", ge=1, le=1000))
    connectivity: Literal[4, 8] = field(default=8, metadata=field_meta("pixel neighbourhood: 4 or 8"))

    def __post_init__(self) -> None:
        if self.max_area and self.max_area < self.min_area:
            raise ValueError(f"blob filter: max_area {self.max_area} is below min_area {self.min_area}")
        if self.max_aspect and self.max_aspect < self.min_aspect:
            raise ValueError(f"blob filter: max_aspect {self.max_aspect} is below min_aspect {self.min_aspect}")


def shape_of(crop: np.ndarray) -> tuple[float, float, float, float, float]:
    """(area, cx, cy, orientation, circularity) of a binary uint8 crop (nonzero = blob), crop coordinates."""
    m = cv2.moments(crop, binaryImage=True)
    a = m["m00"]
    if a <= 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    cx, cy = m["m10"] / a, m["m01"] / a
    orientation = 0.5 * math.atan2(2.0 * m["mu11"], m["mu20"] - m["mu02"])
    if orientation <= -math.pi / 2:
        orientation += math.pi
    contours, _ = cv2.findContours(crop, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_TC89_L1)
    perim = sum(cv2.arcLength(c, True) for c in contours)
    # The contour runs through boundary pixel centres (P is short by ~pi); TC89 keeps the staircase from inflating P.
    circ = min(1.0, 4.0 * math.pi * a / (perim + math.pi) ** 2) if perim > 0 else 1.0
    return a, cx, cy, orientation, circ


def find_blobs(mask: np.ndarray, label: str = "", origin: tuple[int, int] = (0, 0),
               filt: BlobFilterConfig | None = None, labels_buf: np.ndarray | None = None) -> list[Detection]:
    """Blobs of a binary mask, largest first, in full-frame pixels (`origin` = the mask's top-left in the frame).

    `labels_buf` (int32, mask's shape) avoids allocating the label image each call.
    """
    f = filt or BlobFilterConfig()
    if mask.size == 0:
        return []
    if labels_buf is None:
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=f.connectivity, ltype=cv2.CV_32S)
    else:
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, labels=labels_buf, connectivity=f.connectivity,
                                                              ltype=cv2.CV_32S)
    if n <= 1:
        return []
    st = stats[1:]
    area = st[:, cv2.CC_STAT_AREA].astype(np.float64)
    bw, bh = st[:, cv2.CC_STAT_WIDTH].astype(np.float64), st[:, cv2.CC_STAT_HEIGHT].astype(np.float64)
    aspect, fill = bw / bh, area / (bw * bh)
    ok = area >= f.min_area
    if f.max_area:
        ok &= area <= f.max_area
    if f.min_aspect:
        ok &= aspect >= f.min_aspect
    if f.max_aspect:
        ok &= aspect <= f.max_aspect
    if f.min_fill:
        ok &= fill >= f.min_fill
    cand = np.flatnonzero(ok)
    cand = cand[np.argsort(-area[cand], kind="stable")]
    ox, oy = origin
    out: list[Detection] = []
    for j in cand:
        x, y, w, h = (int(v) for v in st[j, :4])
        crop = (labels[y:y + h, x:x + w] == j + 1).view(np.uint8)
        a, cx, cy, orient, circ = shape_of(crop)
        if circ < f.min_circularity:
            continue
        out.append(Detection(box=Rect(x + ox, y + oy, w, h), centroid=(x + ox + cx, y + oy + cy), area=a,
                             label=label, fill=float(fill[j]), aspect=float(aspect[j]), orientation=orient,
                             circularity=circ))
        if len(out) >= f.max_blobs:
            break
    return out


class ColourBlobDetector:
    """Colour classes -> blobs in one call per frame: smooth, segment, clean, label, filter.

    Keeps its scratch buffers between frames. Every call may be limited to a
    search `window` (coordinates stay full-frame) and to pixels where
    `within` (a full-frame uint8 mask, e.g. the motion mask) is nonzero.
    """

    def __init__(self, classes: Sequence[ColourClassConfig], filters: FilterConfig | None = None,
                 blobs: BlobFilterConfig | None = None, method: Literal["auto", "inrange", "lut"] = "auto") -> None:
        self.segmenter = ColourSegmenter(classes, method=method)
        self.filters = Filters(filters)
        self.blob_filter = blobs or BlobFilterConfig()
        self._scratch = _Scratch()

    def masks(self, image_bgr: np.ndarray, window: Rect | None = None,
              within: np.ndarray | None = None) -> tuple[Rect, dict[str, np.ndarray]]:
        """Filtered per-class masks over the clipped window (views valid until the next call)."""
        h, w = image_bgr.shape[:2]
        win = Rect(0, 0, w, h) if window is None else window.clip(w, h)
        if win.empty:
            return win, {}
        roi = image_bgr[win.y:win.y + win.h, win.x:win.x + win.w]
        roi = self.filters.smooth(roi)
        _, masks = self.segmenter.masks(roi)
        if within is not None:
            if within.shape[:2] != (h, w):
                raise ValueError(f"colour detector: `within` mask is {within.shape}, expected the frame's {(h, w)}")
            allowed = within[win.y:win.y + win.h, win.x:win.x + win.w]
        for m in masks.values():
            if within is not None:
                cv2.bitwise_and(m, allowed, dst=m)
            self.filters.clean(m)
        return win, masks

    def detect(self, image_bgr: np.ndarray, window: Rect | None = None,
               within: np.ndarray | None = None) -> list[Detection]:
        """All classes' blobs in full-frame pixels, each labelled with its class name, largest first per class."""
        win, masks = self.masks(image_bgr, window, within)
        if win.empty:
            return []
        labels = self._scratch.get("labels", (win.h, win.w), np.int32)
        out: list[Detection] = []
        for name, m in masks.items():
            out.extend(find_blobs(m, name, (win.x, win.y), self.blob_filter, labels))
        return out
