"""Where the body itself has just been (odometry), and how far straight back it can reverse staying there.

Why: a base with no ranger covering its rear (the Kobuki, the PWM base)
cannot see what it would back into, so the follower backs up at
`max_reverse` only. But the floor the body drove over a few seconds ago
held the body: no wall, no furniture, no drop was there, and on the way
in it was ahead, in front of the camera, the front rangers and the
bumper. Reversing along that strip is retracing known ground, not
backing up blind. `BodyTrail` keeps the body's recent path and answers
how far the body can back straight up (along its heading) with its
centre staying within `width` of that path. The follower then lets a
target that comes at the robot be backed off faster, never faster than
lets the base stop (at its own deceleration) before the strip ends.

What it cannot know: something that moved onto the strip since (a person
walking behind), so the path is forgotten after `window` seconds, and the
speed stays bounded by `chase_reverse`. Odometry drift over that window is
small next to `width`.
"""

from __future__ import annotations

import math
from collections import deque

MAX_SEGMENT = 0.25  # m: farther than any base drives in one tick; a longer step between positions is a jump


class BodyTrail:
    """The body's recent positions (odometry frame), thinned to one point every `spacing` m."""

    def __init__(self, window: float = 10.0, width: float = 0.05, spacing: float = 0.02) -> None:
        if window < 0 or width <= 0 or spacing <= 0:
            raise ValueError(f"BodyTrail: window must be >= 0 and width, spacing > 0 "
                             f"(got {window}, {width}, {spacing})")
        self.window = window  # s: older positions are forgotten (something may have moved there since)
        self.width = width  # m: how far the centre may stray sideways from the path and still be on it
        self.spacing = spacing  # m between kept points
        self._points: deque[tuple[float, float, float]] = deque()  # (time, x, y), oldest first

    def add(self, now: float, x: float, y: float) -> None:
        """The body's position now; a point closer than `spacing` to the last one kept only moves time on."""
        pts = self._points
        if pts and math.hypot(x - pts[-1][1], y - pts[-1][2]) < self.spacing:
            pts[-1] = (now, pts[-1][1], pts[-1][2])  # still here: the last point stays fresh
        else:
            pts.append((now, x, y))
        while pts and now - pts[0][0] > self.window:
            pts.popleft()

    def __len__(self) -> int:
        return len(self._points)

    def _near_path(self, px: float, py: float, segments: list[tuple[float, float, float, float]]) -> bool:
        w2 = self.width * self.width
        for ax, ay, bx, by in segments:
            dx, dy = bx - ax, by - ay
            L2 = dx * dx + dy * dy
            u = 0.0 if L2 <= 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
            ex, ey = ax + u * dx - px, ay + u * dy - py
            if ex * ex + ey * ey <= w2:
                return True
        return False

    def room_behind(self, x: float, y: float, theta: float, limit: float = 1.0, step: float = 0.02) -> float:
        """How far (m, up to `limit`) the body at (x, y) facing `theta` can reverse in a straight line with
        its centre staying on the recent path, less `width` (the body may stray that far off the ground it
        covered). 0 when it has not been behind itself (it has just turned round, or never moved)."""
        reach = limit + self.width + MAX_SEGMENT
        # consecutive positions make the path's segments (the body went straight from one to the next within
        # a tick); a longer jump is an odometry reset, not ground the body covered
        segments = [(a[1], a[2], b[1], b[2]) for a, b in zip(self._points, list(self._points)[1:])
                    if math.hypot(b[1] - a[1], b[2] - a[2]) <= MAX_SEGMENT
                    and math.hypot(a[1] - x, a[2] - y) <= reach]
        if not segments:
            return 0.0
        bx, by = -math.cos(theta), -math.sin(theta)
        s = 0.0
        while s + step <= limit + 1e-9:
            if not self._near_path(x + (s + step) * bx, y + (s + step) * by, segments):
                break
            s += step
        return max(0.0, s - self.width)
