"""Motion blobs by frame differencing (seeds 000, 002) and ego-motion frame rejection (seed 000).

A pixel moved when, on any channel, it differs from the same pixel of the
previous frame by more than that channel's tolerance (seed 000's "error
intervals"). Moving pixels form blobs exactly as colour pixels do (a uniformly coloured
mover shows as its leading and trailing edges). When too
large a share of the image moved, the camera or robot itself turned: seed
000 discards such a frame instead of feeding it to the trackers, so the
result says `ego_motion` and the caller skips the tracker update.

The share is measured over the whole frame (on a 1-in-`ego_stride`^2 pixel
subsample when a search window limits the blob search), so a target that
fills a small window does not read as the camera moving.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.schema import field_meta
from vision.blobs import BlobFilterConfig, ColourBlobDetector, find_blobs
from vision.colour import _Scratch
from vision.types import Detection, Rect

log = logging.getLogger(__name__)


@dataclass
class MotionConfig:
    """Frame differencing: per-channel tolerance (B, G, R grey levels) and the ego-motion share.

    As the pipeline's `perception.motion` section: `enabled` runs the ego-motion
    test on every frame, `compensate` measures the global image shift of an
    ego-motion frame (phase correlation) so trackers coast by it.
    """

    enabled: bool = field(default=True, metadata=field_meta("run the ego-motion test every frame (pipeline)"))
    compensate: bool = field(default=True, metadata=field_meta("measure an ego-motion frame's global image shift and move the trackers' predictions by it"))
    min_response: float = field(default=0.05, metadata=field_meta("phase-correlation peak below which the measured shift is not trusted", "", ge=0, le=1))
    tolerance: list[float] = field(default_factory=lambda: [25.0, 25.0, 25.0],
                                   metadata=field_meta("largest per-channel change (B, G, R) that is not motion", "grey levels"))
    ego_fraction: float = field(default=0.3, metadata=field_meta("share of moved pixels above which the frame is ego motion", "", gt=0, le=1))
    ego_stride: int = field(default=4, metadata=field_meta("subsample step for the whole-frame share when a window is used", "px", ge=1, le=16))
    dilate: int = field(default=3, metadata=field_meta("dilation of the motion mask, joining a mover's fragments (odd, 0 off)", "px", ge=0, le=31))
    blobs: BlobFilterConfig = field(default_factory=lambda: BlobFilterConfig(min_area=30.0),
                                    metadata=field_meta("which moving regions count as motion blobs"))

    def __post_init__(self) -> None:
        if len(self.tolerance) != 3:
            raise ValueError(f"motion tolerance: {len(self.tolerance)} numbers, expected 3 (B, G, R)")
        for i, t in enumerate(self.tolerance):
            if not 0 <= t <= 255:
                raise ValueError(f"motion tolerance[{i}] = {t}, expected 0..255 grey levels")
        if not 0 < self.ego_fraction <= 1:
            raise ValueError(f"motion ego_fraction: {self.ego_fraction}, expected a share in (0, 1]")
        if not 1 <= self.ego_stride <= 16:
            raise ValueError(f"motion ego_stride: {self.ego_stride}, expected 1..16 px")
        if self.dilate and (self.dilate < 3 or self.dilate % 2 == 0):
            raise ValueError(f"motion dilate: {self.dilate}, expected 0 (off) or an odd size >= 3")


@dataclass(frozen=True)
class MotionResult:
    """One frame's motion: blobs (full-frame px), the moved share (0..1), whether it was ego motion.

    `mask` is the full-frame motion mask (255 = moved, only inside `window`),
    a buffer reused on the next call. On the first frame nothing has moved.
    """

    blobs: tuple[Detection, ...]
    moved_fraction: float
    ego_motion: bool
    window: Rect
    mask: np.ndarray


class MotionDetector:
    """Keeps the previous frame and differences each new one against it."""

    def __init__(self, cfg: MotionConfig | None = None) -> None:
        self.cfg = cfg or MotionConfig()
        self._prev: np.ndarray | None = None
        self._scratch = _Scratch()
        self._tol = tuple(int(t) for t in self.cfg.tolerance)
        d = self.cfg.dilate
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d)) if d else None
        self._open = cv2.getStructuringElement(cv2.MORPH_RECT, (3, 3))

    def reset(self) -> None:
        """Forget the previous frame (after a camera jump, so it is not read as motion)."""
        self._prev = None

    def _moved(self, cur: np.ndarray, prev: np.ndarray, key: str) -> np.ndarray:
        shape = cur.shape[:2]
        diff = cv2.absdiff(cur, prev, dst=self._scratch.get(key + "diff", shape + (3,)))
        still = cv2.inRange(diff, (0, 0, 0), self._tol, dst=self._scratch.get(key + "still", shape))
        return cv2.bitwise_not(still, dst=still)

    def _moved_shifted(self, cur: np.ndarray, prev: np.ndarray, shift: tuple[float, float], sl) -> np.ndarray:
        """Moved pixels of `cur[sl]` against `prev` moved by `shift`, forgiving a pixel of error in it.

        A measured shift is good to about a pixel (tests/vision); a still
        blob's edges misregistered by one would read as moving, so a pixel
        moved only if it differs from the last frame at every integer shift
        within one of the measured one.
        """
        h, w = cur.shape[:2]
        x0, y0 = int(round(shift[0])), int(round(shift[1]))
        aligned = self._scratch.get("aligned", cur.shape)
        c = cur[sl]
        still_any = self._scratch.get("stillany", c.shape[:2])
        still_any.fill(0)
        for dy in (y0 - 1, y0, y0 + 1):
            for dx in (x0 - 1, x0, x0 + 1):
                a, b = _overlap((h, w), dx, dy)
                np.copyto(aligned, cur)  # the newly seen strip reads as still
                if a is not None:
                    aligned[a] = prev[b]
                diff = cv2.absdiff(c, aligned[sl], dst=self._scratch.get("sdiff", c.shape))
                still = cv2.inRange(diff, (0, 0, 0), self._tol, dst=self._scratch.get("sstill", c.shape[:2]))
                cv2.bitwise_or(still_any, still, dst=still_any)
        moved = cv2.bitwise_not(still_any, dst=self._scratch.get("smoved", c.shape[:2]))
        # A still object's anti-aliased rim shifted by a fraction of a pixel changes in a line one
        # pixel wide; a mover's leading and trailing edges are as wide as its motion: open by 3 x 3.
        return cv2.erode(moved, self._open, dst=moved)

    def update(self, image_bgr: np.ndarray, window: Rect | None = None,
               shift: tuple[float, float] | None = None) -> MotionResult:
        """Difference `image_bgr` against the previous frame (then remember it); blobs only inside `window`.

        `shift` (px, this frame minus the last, e.g. `EgoEstimate.shift`) is the
        view's own motion: the last frame is moved by it first, so after a turn
        only what moved differently from the background (a target) shows.
        """
        if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.dtype != np.uint8:
            raise ValueError(f"motion detector: expected a BGR uint8 H x W x 3 image, got {image_bgr.dtype} {image_bgr.shape}")
        h, w = image_bgr.shape[:2]
        win = Rect(0, 0, w, h) if window is None else window.clip(w, h)
        mask = self._scratch.get("mask", (h, w))
        mask.fill(0)
        prev = self._prev
        if prev is None or prev.shape != image_bgr.shape:
            self._prev = self._scratch.get("prev", image_bgr.shape)
            np.copyto(self._prev, image_bgr)
            return MotionResult((), 0.0, False, win, mask)
        last = prev
        if shift is not None and window is not None:  # the whole-frame share, at the nearest whole shift
            dx, dy = int(round(shift[0])), int(round(shift[1]))
            a, b = _overlap((h, w), dx, dy)
            last = self._scratch.get("aligned1", image_bgr.shape)
            np.copyto(last, image_bgr)
            if a is not None:
                last[a] = prev[b]
        blobs: tuple[Detection, ...] = ()
        if not win.empty:
            sl = np.s_[win.y:win.y + win.h, win.x:win.x + win.w]
            moved = (self._moved(image_bgr[sl], last[sl], "win") if shift is None
                     else self._moved_shifted(image_bgr, prev, shift, sl))
            if window is None:
                fraction = cv2.countNonZero(moved) / float(moved.size)
            if self._kernel is not None:
                cv2.dilate(moved, self._kernel, dst=moved)
            mask[sl] = moved
            labels = self._scratch.get("labels", (win.h, win.w), np.int32)
            blobs = tuple(find_blobs(moved, "motion", (win.x, win.y), self.cfg.blobs, labels))
        if window is not None or win.empty:
            s = self.cfg.ego_stride
            # OpenCV needs each row's pixels contiguous: copy the subsamples into kept buffers first.
            cur_s = self._scratch.get("subcur", image_bgr[::s, ::s].shape)
            prev_s = self._scratch.get("subprev", cur_s.shape)
            np.copyto(cur_s, image_bgr[::s, ::s])
            np.copyto(prev_s, last[::s, ::s])
            sub = self._moved(cur_s, prev_s, "sub")
            fraction = cv2.countNonZero(sub) / float(sub.size)
        np.copyto(prev, image_bgr)
        ego = fraction > self.cfg.ego_fraction
        if ego:
            log.debug("ego motion: %.0f%% of pixels moved", 100.0 * fraction)
        return MotionResult(blobs, float(fraction), ego, win, mask)


@dataclass(frozen=True)
class EgoEstimate:
    """One frame's whole-image motion: moved share (0..1, uncompensated, seed 000's measure),
    whether that makes it an ego-motion frame, and the global shift (full-frame px, this frame
    minus the last) when it was measured and trusted, else None."""

    moved_fraction: float
    ego_motion: bool
    shift: tuple[float, float] | None = None
    response: float = 0.0
    residual_fraction: float = 1.0  # moved share once the shift is undone (1 when not measured)
    ego_fraction: float = 0.3

    @property
    def explained(self) -> bool:
        """An ego-motion frame the measured shift accounts for: registered to the last, still usable."""
        return self.shift is not None and self.residual_fraction <= self.ego_fraction


class EgoMotion:
    """Seed 000's ego-motion test, cheap enough for every frame: a 1-in-`ego_stride` subsample.

    The moved share is counted on the subsample with the per-channel
    tolerance. On an ego-motion frame the global shift is measured by phase
    correlation of the subsampled grey images (a body or head turn moves the
    whole view by about one vector), so a caller can move its predictions
    with the view. All buffers are kept between frames.
    """

    def __init__(self, cfg: MotionConfig | None = None) -> None:
        self.cfg = cfg or MotionConfig()
        self._tol = tuple(int(t) for t in self.cfg.tolerance)
        self._scratch = _Scratch()
        self._prev: np.ndarray | None = None
        self._bufs: list[np.ndarray] | None = None
        self._hann: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous frame (after a camera jump, so it is not read as motion)."""
        self._prev = None

    def update(self, image_bgr: np.ndarray) -> EgoEstimate:
        """Compare `image_bgr` with the previous frame (then remember it)."""
        s = self.cfg.ego_stride
        h, w = image_bgr.shape[:2]
        size = (max(1, -(-w // s)), max(1, -(-h // s)))
        # Two kept buffers alternate as this frame's and the last frame's subsample.
        if self._bufs is None or self._bufs[0].shape[:2] != (size[1], size[0]):
            self._bufs = [np.empty((size[1], size[0], 3), np.uint8) for _ in range(2)]
            self._prev = None
        cur = self._bufs[1] if self._prev is self._bufs[0] else self._bufs[0]
        if s == 1:
            np.copyto(cur, image_bgr)
        else:  # every s-th pixel (an exact integer scale picks pixels 0, s, 2s, ...): cheap
            cv2.resize(image_bgr, size, dst=cur, interpolation=cv2.INTER_NEAREST)
        prev, self._prev = self._prev, cur
        if prev is None:
            return EgoEstimate(0.0, False)
        shape = cur.shape[:2]
        diff = cv2.absdiff(cur, prev, dst=self._scratch.get("diff", cur.shape))
        still = cv2.inRange(diff, (0, 0, 0), self._tol, dst=self._scratch.get("still", shape))
        fraction = 1.0 - cv2.countNonZero(still) / float(still.size)
        ego = fraction > self.cfg.ego_fraction
        shift: tuple[float, float] | None = None
        response, residual = 0.0, 1.0
        if ego and self.cfg.compensate and min(shape) >= 8:
            if self._hann is None or self._hann.shape != shape:
                self._hann = cv2.createHanningWindow((shape[1], shape[0]), cv2.CV_32F)
            (dx, dy), response = cv2.phaseCorrelate(self._grey(prev, "g0"), self._grey(cur, "g1"), self._hann)
            if response >= self.cfg.min_response:
                shift = (float(dx) * s, float(dy) * s)
                residual = self._residual(cur, prev, dx, dy)
            log.debug("ego motion: %.0f%% of pixels moved, shift %s (response %.2f, %.0f%% left)",
                      100.0 * fraction, shift, response, 100.0 * residual)
        return EgoEstimate(float(fraction), ego, shift, float(response), float(residual), self.cfg.ego_fraction)

    def _residual(self, cur: np.ndarray, prev: np.ndarray, dx: float, dy: float) -> float:
        """Moved share once `prev` is moved by (dx, dy) subsample px (bilinear), over the part both saw."""
        h, w = cur.shape[:2]
        m = 1  # the interpolated border
        x0, x1 = max(0, int(math.ceil(dx))) + m, w + min(0, int(math.floor(dx))) - m
        y0, y1 = max(0, int(math.ceil(dy))) + m, h + min(0, int(math.floor(dy))) - m
        if x1 - x0 < 4 or y1 - y0 < 4:
            return 1.0
        moved = self._scratch.get("rwarp", cur.shape)
        cv2.warpAffine(prev, np.float32([[1, 0, dx], [0, 1, dy]]), (w, h), dst=moved, flags=cv2.INTER_LINEAR)
        c, p = cur[y0:y1, x0:x1], moved[y0:y1, x0:x1]
        diff = cv2.absdiff(c, p, dst=self._scratch.get("rdiff", c.shape))
        still = cv2.inRange(diff, (0, 0, 0), self._tol, dst=self._scratch.get("rstill", c.shape[:2]))
        return 1.0 - cv2.countNonZero(still) / float(still.size)

    def _grey(self, bgr: np.ndarray, key: str) -> np.ndarray:
        shape = bgr.shape[:2]
        g8 = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY, dst=self._scratch.get(key + "8", shape))
        out = self._scratch.get(key + "f", shape, np.float32)
        np.copyto(out, g8, casting="unsafe")
        return out


def _overlap(shape: tuple[int, int], dx: int, dy: int):
    """Slices (in this frame, in the last) of the part of the view seen in both after a shift of (dx, dy) px."""
    h, w = shape
    if abs(dx) >= w - 1 or abs(dy) >= h - 1:
        return None, None
    ys, yp = (slice(dy, h), slice(0, h - dy)) if dy >= 0 else (slice(0, h + dy), slice(-dy, h))
    xs, xp = (slice(dx, w), slice(0, w - dx)) if dx >= 0 else (slice(0, w + dx), slice(-dx, w))
    return (ys, xs), (yp, xp)


def moving_colour_blobs(detector: ColourBlobDetector, image_bgr: np.ndarray, motion: MotionResult,
                        window: Rect | None = None, min_moving: float = 0.05) -> list[Detection]:
    """Colour blobs that are moving, for a target defined as moving (seed 000); none on an ego-motion frame.

    A colour blob counts when at least `min_moving` of its box is moving
    pixels. Whole colour blobs are kept, not just their moving pixels: a
    uniformly coloured mover only differs at its leading and trailing edges,
    so masking the colour search by the motion mask would cut it to strips.
    The colour search covers `window` (or the motion window), so a tracker's
    search window still bounds the work.
    """
    if motion.ego_motion or not motion.blobs:
        return []
    return [d for d in detector.detect(image_bgr, window if window is not None else motion.window)
            if is_moving(d, motion, min_moving)]


def is_moving(det: Detection, motion: MotionResult, min_moving: float = 0.05) -> bool:
    """At least `min_moving` of `det`'s box moved in `motion` (its mask, full-frame px)."""
    h, w = motion.mask.shape[:2]
    b = det.box.clip(w, h)
    if b.empty:
        return False
    moving = cv2.countNonZero(motion.mask[b.y:b.y + b.h, b.x:b.x + b.w])
    return moving >= min_moving * max(1, det.box.area)


def merge_rects(rects: list[Rect]) -> list[Rect]:
    """Union overlapping rectangles until none overlap, so no pixel is searched (or reported) twice."""
    out = [r for r in rects if not r.empty]
    merged = True
    while merged:
        merged = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a.x < b.x + b.w and b.x < a.x + a.w and a.y < b.y + b.h and b.y < a.y + a.h:
                    x0, y0 = min(a.x, b.x), min(a.y, b.y)
                    x1, y1 = max(a.x + a.w, b.x + b.w), max(a.y + a.h, b.y + b.h)
                    out[i] = Rect(x0, y0, x1 - x0, y1 - y0)
                    del out[j]
                    merged = True
                    break
            if merged:
                break
    return out
