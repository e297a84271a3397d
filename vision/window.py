"""Search windows: where to look for a target next, so detection need not scan the whole frame.

Seed 000 predicts the next search region from the target's last two
positions: start at the last box, add the motion estimate (last - previous)
plus an error allowance (10 %), and search the rectangle spanned by the last
box and the box moved by 110 % of the estimate. When the target is missed the
window widens; after a set number of misses the tracker gives up. When the
camera itself turns (pan/tilt known from the frame) every window is shifted by
the image motion the turn causes, so the prediction stays on the target.
"""

from __future__ import annotations

import math
from typing import Sequence

from core.types import Intrinsics
from vision.types import Rect


def predict_window(previous: Rect | None, last: Rect, margin: float = 0.1) -> Rect:
    """Seed 000's region: the last box swept by (1 + margin) x the motion since the previous box.

    The box is also grown by `margin` on each side, so a target that slows
    down, speeds up by up to `margin`, or changes size a little stays inside.
    """
    if previous is None:
        return last.expand(margin)
    lx, ly = last.centre
    px, py = previous.centre
    dx, dy = (lx - px) * (1.0 + margin), (ly - py) * (1.0 + margin)
    moved = last.shifted(dx, dy)
    return union(last.expand(margin), moved.expand(margin))


def union(a: Rect, b: Rect) -> Rect:
    """Smallest box holding both."""
    x0, y0 = min(a.x, b.x), min(a.y, b.y)
    x1, y1 = max(a.x + a.w, b.x + b.w), max(a.y + a.h, b.y + b.h)
    return Rect(x0, y0, x1 - x0, y1 - y0)


def merge_windows(windows: Sequence[Rect]) -> list[Rect]:
    """Overlapping windows become their union, so no blob is found twice."""
    out: list[Rect] = []
    for w in windows:
        while True:
            hit = next((i for i, o in enumerate(out) if w.iou(o) > 0.0), None)
            if hit is None:
                break
            w = union(w, out.pop(hit))
        out.append(w)
    return out


def widen(window: Rect, factor: float) -> Rect:
    """Grow about the centre by `factor` (1.5 = half as large again in each direction)."""
    if factor <= 1.0:
        return window
    return window.expand((factor - 1.0) / 2.0)


def at_least(window: Rect, size: int) -> Rect:
    """Grow about the centre so neither side is under `size` pixels (tiny targets still get context)."""
    w, h = max(window.w, size), max(window.h, size)
    return Rect(window.x - (w - window.w) // 2, window.y - (h - window.h) // 2, w, h)


def touches_inner_edge(box: Rect, window: Rect, width: int, height: int) -> bool:
    """A blob found in `window` reaches one of its edges that is not the image's own edge.

    Such a blob was cut by the window: its area and centroid are the window's
    part of something bigger (a target that outran its prediction, or two
    same-coloured objects merged into one blob), so it must be measured again
    in a larger window before a tracker can judge it.
    """
    return ((box.x <= window.x and window.x > 0) or (box.y <= window.y and window.y > 0)
            or (box.x + box.w >= window.x + window.w and window.x + window.w < width)
            or (box.y + box.h >= window.y + window.h and window.y + window.h < height))


def camera_shift(d_pan: float, d_tilt: float, camera: Intrinsics) -> tuple[float, float]:
    """Image motion (px) of a distant scene point when the camera turns by d_pan, d_tilt (rad).

    Pan is positive to the left (REP-103): turning left moves the scene right
    in the image (+x). Tilt is positive up: tilting up moves the scene down
    (+y). Exact at the image centre for a pure rotation; off-centre points
    move slightly more, which the window margin absorbs.
    """
    return camera.fx * math.tan(d_pan), camera.fy * math.tan(d_tilt)


class SearchWindow:
    """One tracker's window: its last two boxes, its misses, and the pan/tilt it last saw them at.

    `window()` is where to look in the next frame (clipped to the image), or
    None once the tracker has given up (`expired`).

    A target hidden inside a bigger blob of its own colour (a same-coloured
    object passing in front of it) is neither found nor missed: the tracker
    coasts on its prediction (`occluded`), the window follows the prediction
    without widening, and it gives up only after `max_occluded` such frames
    (default 5 x `max_misses`: a crossing takes longer than a plain miss may).
    """

    def __init__(self, width: int, height: int, margin: float = 0.1, widen_factor: float = 1.5,
                 max_misses: int = 10, min_size: int = 16, max_occluded: int | None = None) -> None:
        self.width, self.height = width, height
        self.margin, self.widen_factor = margin, widen_factor
        self.max_misses, self.min_size = max_misses, min_size
        self.max_occluded = 5 * max(1, max_misses) if max_occluded is None else max_occluded
        self.previous: Rect | None = None
        self.last: Rect | None = None
        self.misses = 0
        self.occluded_frames = 0

    @property
    def expired(self) -> bool:
        return self.last is None or self.misses > self.max_misses or self.occluded_frames > self.max_occluded

    def found(self, box: Rect) -> None:
        """The target was seen at `box` in this frame."""
        # After misses the previous box is stale: motion over a gap is not per-frame motion.
        self.previous = self.last if self.misses == 0 else None
        self.last = box
        self.misses = 0
        self.occluded_frames = 0

    def occluded(self, box: Rect) -> None:
        """The target is predicted at `box`, hidden in a bigger blob of its colour: follow the prediction."""
        self.previous = self.last if self.misses == 0 else None
        self.last = box
        self.misses = 0
        self.occluded_frames += 1

    def missed(self) -> None:
        """The target was not found in its window in this frame: widen, and count towards giving up."""
        self.misses += 1

    def shift(self, dx: float, dy: float) -> None:
        """Move the remembered boxes by the image motion the camera caused (px)."""
        if self.last is not None:
            self.last = self.last.shifted(dx, dy)
        if self.previous is not None:
            self.previous = self.previous.shifted(dx, dy)

    def window(self) -> Rect | None:
        """Where to search next, clipped to the image; None when expired or off-image."""
        if self.expired:
            return None
        assert self.last is not None
        win = predict_window(self.previous, self.last, self.margin)
        if self.misses:
            win = widen(win, self.widen_factor ** self.misses)
        win = at_least(win, self.min_size).clip(self.width, self.height)
        return None if win.empty else win
