"""The target detector the trackers use: the colour blobs of `vision.blobs`, filtered by the target definition.

`vision.blobs.ColourBlobDetector` does the segmentation in a whole frame or
a search window, keeping its scratch buffers between frames; this adds the
target's size and shape test (seed 000: "a small round blue object") and
learning a colour from a box for tracking-benchmark style `--init`. Any
object with `detect(image_bgr, window) -> list[Detection]` fits
`Pipeline(detector=...)`.
"""

from __future__ import annotations

import logging
import math
from typing import Protocol, Sequence

import cv2
import numpy as np

from vision.blobs import BlobFilterConfig, ColourBlobDetector
from vision.circles import find_circles
from vision.colour import HUE_PERIOD, ColourClassConfig, ColourSegmenter, pixels_in_space
from vision.colour_learn import learn_colour_class
from vision.config import TargetConfig
from vision.filters import FilterConfig
from vision.split import split_oversized
from vision.types import Detection, Rect
from vision.window import merge_windows

COARSE_MIN_WIDTH = 320  # below this a subsampled scan would lose small targets for little gain

log = logging.getLogger(__name__)


class Detector(Protocol):
    def detect(self, image_bgr: np.ndarray, window: Rect | None = None) -> list[Detection]: ...


def shape_ok(shape: str, det: Detection, cut_rows: bool = False, cut_cols: bool = False) -> bool:
    """Seed 000's shape part of a target definition, on the box aspect and fill.

    `cut_rows`: the blob touches the frame's top or bottom edge, so its box
    may be shorter than the object (a near ball half under the view);
    `cut_cols`: the left or right edge, so it may be narrower. The aspect is
    then only held to the side a cut cannot explain: a ball cut by the
    bottom edge is as wide as it is tall or wider, never much taller.
    """
    if shape in ("any", "circle"):  # circle: judged by the circle detector on the mask
        return True
    aspect, fill = det.aspect, det.fill
    if shape in ("round", "square"):
        low = 0.0 if cut_cols else 0.6
        high = math.inf if cut_rows else 1.0 / 0.6
        if not low <= aspect <= high:
            return False
        # A disc fills pi/4 (0.785) of its box, a square all of it.
        return 0.55 <= fill <= 0.92 if shape == "round" else fill > 0.85
    if shape == "tall":
        return aspect < 0.8
    return aspect > 1.25  # wide


class TargetDetector:
    """Blobs of the target's colour classes that pass its size and shape tests, largest first.

    Segmentation (colour spaces, hue wrap, filters) is
    `ColourBlobDetector.masks`; the blobs are read straight off
    connectedComponentsWithStats (its centroids are the blob's first
    moments), which is all the trackers need and about half the cost of a
    per-blob contour and moments pass in a tracked step.
    """

    def __init__(self, target: TargetConfig, filters: FilterConfig | None = None,
                 colours: Sequence[ColourClassConfig] | None = None, max_blobs: int = 16, coarse: int = 1) -> None:
        self.target = target
        self.colours = list(colours if colours is not None else target.colours)
        blob_filter = BlobFilterConfig(min_area=max(1.0, target.min_area),
                                       max_area=0.0 if target.max_area >= 1e9 else target.max_area,
                                       min_fill=target.min_fill, max_blobs=max_blobs)
        self._filter = blob_filter
        self._blobs = ColourBlobDetector(self.colours, filters, blob_filter) if self.colours else None
        self._labels: np.ndarray | None = None
        self.coarse = coarse
        self._small: np.ndarray | None = None
        # One target's area (px^2), set by the pipeline from its tracks when target.split_merged is on:
        # a blob of about twice it is cut in two (vision.split). None: nothing is split.
        self.split_area: float | None = None

    def set_colours(self, classes: Sequence[ColourClassConfig]) -> None:
        """Segment with `classes` from now on (same names; e.g. a hue window moved by vision.hue_follow)."""
        if self._blobs is not None:
            self._blobs.segmenter = ColourSegmenter(classes)

    def _label_buffer(self, shape: tuple[int, int]) -> np.ndarray | None:
        # Kept only for the whole frame: a window's label image is small and its size changes.
        if self._labels is None or self._labels.shape != shape:
            self._labels = np.empty(shape, np.int32)
        return self._labels

    def detect(self, image_bgr: np.ndarray, window: Rect | None = None) -> list[Detection]:
        """Target blobs inside `window` (whole frame when None), in full-frame pixels."""
        if self._blobs is None:
            return []
        if window is None and self.coarse > 1 and image_bgr.shape[1] >= COARSE_MIN_WIDTH:
            return self._detect_coarse(image_bgr)
        return self._detect(image_bgr, window)

    def detect_any_shape(self, image_bgr: np.ndarray, window: Rect) -> list[Detection]:
        """Blobs of the target's colours in `window` of at least min_area, shape, fill and max_area untested.

        For measuring the whole of a blob a search window cut (vision.pipeline):
        the trackers then judge it by its size, e.g. as two targets merged.
        """
        if self._blobs is None:
            return []
        return self._detect(image_bgr, window, check_shape=False)

    def _detect_coarse(self, image_bgr: np.ndarray) -> list[Detection]:
        """Seed 000's economy for whole-frame scans: find candidates on every k-th pixel, measure them at full size.

        Centroids, areas and boxes come from the full-resolution pass in each
        candidate's window, so accuracy is unchanged; only blobs smaller than
        about k x k pixels can be missed.
        """
        k = self.coarse
        h, w = image_bgr.shape[:2]
        size = (w // k, h // k)
        if self._small is None or self._small.shape[:2] != (size[1], size[0]):
            self._small = np.empty((size[1], size[0], 3), np.uint8)
        small = cv2.resize(image_bgr, size, dst=self._small, interpolation=cv2.INTER_NEAREST)
        cands = self._detect(small, None, min_area=max(1.0, self._filter.min_area / (k * k) * 0.5), check_shape=False)
        wins = merge_windows([Rect(d.box.x * k - 2 * k, d.box.y * k - 2 * k, (d.box.w + 4) * k, (d.box.h + 4) * k)
                              for d in cands])
        out: list[Detection] = []
        for win in wins:
            out.extend(self._detect(image_bgr, win))
        out.sort(key=lambda d: -d.area)
        return out

    def _detect(self, image_bgr: np.ndarray, window: Rect | None, min_area: float | None = None,
                check_shape: bool = True) -> list[Detection]:
        win, masks = self._blobs.masks(image_bgr, window)
        if win.empty:
            return []
        full = window is None
        frame_h, frame_w = image_bgr.shape[:2]
        f, shape = self._filter, self.target.shape
        least = f.min_area if min_area is None else min_area
        out: list[Detection] = []
        split = self.split_area if check_shape and self.target.split_merged else None
        for name, mask in masks.items():
            if check_shape and shape == "circle":
                out.extend(d for d in find_circles(mask, self.target.circle, (win.x, win.y), name)
                           if self._size_ok(d, least))
                continue
            labels = self._label_buffer(mask.shape) if full else None
            n, _, stats, cents = cv2.connectedComponentsWithStats(mask, labels=labels, connectivity=8,
                                                                   ltype=cv2.CV_32S)
            found: list[Detection] = []
            for k in range(1, n):
                x, y, bw, bh, area = (int(v) for v in stats[k])
                if area < least:
                    continue
                fill, aspect = area / float(bw * bh), bw / float(bh)
                found.append(Detection(box=Rect(x + win.x, y + win.y, bw, bh),
                                       centroid=(float(cents[k, 0]) + win.x, float(cents[k, 1]) + win.y),
                                       area=float(area), label=name, fill=fill, aspect=aspect,
                                       circularity=min(1.0, fill * 4.0 / math.pi)))
            if split:  # before the size and shape tests, which two merged targets fail
                found = split_oversized(mask, found, split, origin=(win.x, win.y))
            for d in found:
                if not check_shape or (self._size_ok(d, least) and d.fill >= f.min_fill
                                       and shape_ok(shape, d, *_frame_cut(d.box, frame_w, frame_h))):
                    out.append(d)
        out.sort(key=lambda d: -d.area)
        return out

    def _size_ok(self, d: Detection, least: float) -> bool:
        f = self._filter
        return d.area >= least and not (f.max_area and d.area > f.max_area)


def _frame_cut(box: Rect, width: int, height: int) -> tuple[bool, bool]:
    """(touches the top or bottom edge, touches the left or right edge) of a `width` x `height` frame."""
    return box.y <= 0 or box.y + box.h >= height, box.x <= 0 or box.x + box.w >= width


# Least tolerance per channel when learning from a box: a ball is shaded (darker rim, highlight),
# and lighting drifts over a recording, so the core's own spread is too tight. Chosen so every
# pixel of a shaded, noisy rendered ball (fakes/render.py) at 0.5-4 m is kept (tests/vision).
# HSV is the default: shading moves a colour along V only, while in L*a*b* a red ball's own
# shadow (a 168) lies further from its lit side (a 196) than an orange-red decoy does (a 178).
_LEARN_MIN_TOLERANCE = {"lab": (70.0, 20.0, 20.0), "hsv": (4.0, 40.0, 100.0), "yuv": (20.0, 20.0),
                        "rgb": (60.0, 60.0, 60.0)}


def learn_target_colour(image_bgr: np.ndarray, box: Rect, space: str = "hsv", name: str = "target") -> ColourClassConfig:
    """A colour class from a box drawn round the target (`robot track --init`).

    A box round a ball holds background in its corners, so only the central
    half is learnt; each tolerance is then widened to at least
    `_LEARN_MIN_TOLERANCE` for shading and lighting drift.
    """
    h, w = image_bgr.shape[:2]
    b = box.clip(w, h)
    if b.empty:
        raise ValueError(f"--init box {box.x},{box.y},{box.w},{box.h} lies outside the {w}x{h} image")
    core = Rect(b.x + b.w // 4, b.y + b.h // 4, max(1, b.w // 2), max(1, b.h // 2))
    # A loosely drawn box still holds some background: learn only from the pixels near the
    # core's median colour (the target's majority), so background does not widen the class.
    px = pixels_in_space(image_bgr[core.y:core.y + core.h, core.x:core.x + core.w].reshape(-1, 3), space)
    med = np.median(px, axis=0)
    diff = np.abs(px - med)
    if space == "hsv":
        diff[:, 0] = np.minimum(diff[:, 0], HUE_PERIOD - diff[:, 0])
    near = np.all(diff <= np.maximum(2.5 * np.median(diff, axis=0), 4.0), axis=1)
    mask = np.zeros(image_bgr.shape[:2], np.uint8)
    mask[core.y:core.y + core.h, core.x:core.x + core.w] = near.reshape(core.h, core.w).astype(np.uint8)
    c = learn_colour_class(image_bgr, core, mask=mask, space=space, name=name, spread=3.0)
    least = _LEARN_MIN_TOLERANCE[space]
    lower = [max(v, m) for v, m in zip(c.lower, least)]
    upper = [max(v, m) for v, m in zip(c.upper, least)]
    c = ColourClassConfig(name=c.name, space=c.space, centre=list(c.centre), lower=lower, upper=upper)
    log.info("learnt colour %s from box %s,%s,%s,%s: centre %s lower %s upper %s",
             name, box.x, box.y, box.w, box.h, c.centre, c.lower, c.upper)
    return c
