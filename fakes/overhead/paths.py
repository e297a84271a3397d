"""Car motion on the table: each path gives the pose and velocity at any time (pure functions of t)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fakes.overhead.world_file import Loop, Random, Still, Waypoints


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    heading: float
    vx: float
    vy: float


def _chaikin(pts: np.ndarray, closed: bool, rounds: int = 4) -> np.ndarray:
    """Corner cutting: rounds the corners so a car turns smoothly instead of spinning on the spot."""
    for _ in range(rounds):
        nxt = np.roll(pts, -1, axis=0) if closed else pts[1:]
        cur = pts if closed else pts[:-1]
        q = 0.75 * cur + 0.25 * nxt
        r = 0.25 * cur + 0.75 * nxt
        out = np.empty((2 * len(cur), 2))
        out[0::2], out[1::2] = q, r
        pts = out if closed else np.vstack([pts[:1], out, pts[-1:]])
    return pts


class CurvePath:
    """A dense polyline driven at constant speed (standing still inside `stops`), looping if closed."""

    def __init__(self, pts: np.ndarray, speed: float, closed: bool, stops: list[tuple[float, float]]) -> None:
        if closed:
            pts = np.vstack([pts, pts[:1]])
        seg = np.diff(pts, axis=0)
        seglen = np.hypot(seg[:, 0], seg[:, 1])
        keep = seglen > 1e-9
        self.pts = np.vstack([pts[:1], pts[1:][keep]])
        seg = seg[keep]
        seglen = seglen[keep]
        self.s = np.concatenate([[0.0], np.cumsum(seglen)])
        self.length = float(self.s[-1])
        self.dirs = np.arctan2(seg[:, 1], seg[:, 0])
        self.speed = speed
        self.closed = closed
        self.stops = sorted(stops)

    def _moving_time(self, t: float) -> tuple[float, bool]:
        stopped = 0.0
        halted = False
        for a, b in self.stops:
            if t >= b:
                stopped += b - a
            elif t > a:
                stopped += t - a
                halted = True
        return t - stopped, halted

    def pose(self, t: float) -> Pose:
        tm, halted = self._moving_time(t)
        dist = self.speed * max(0.0, tm)
        moving = not halted and self.speed > 0.0
        if self.closed:
            dist %= self.length
        elif dist >= self.length:
            dist = self.length
            moving = False
        i = int(np.clip(np.searchsorted(self.s, dist, side="right") - 1, 0, len(self.dirs) - 1))
        f = (dist - self.s[i]) / max(1e-12, self.s[i + 1] - self.s[i])
        p = self.pts[i] + f * (self.pts[i + 1] - self.pts[i])
        h = float(self.dirs[i])
        v = self.speed if moving else 0.0
        return Pose(float(p[0]), float(p[1]), h, v * math.cos(h), v * math.sin(h))


class StillPath:
    def __init__(self, p: Still) -> None:
        self.p = p

    def pose(self, t: float) -> Pose:
        h = math.atan2(math.sin(self.p.heading + self.p.spin * t), math.cos(self.p.heading + self.p.spin * t))
        return Pose(self.p.x, self.p.y, h, 0.0, 0.0)


def build(path: Loop | Waypoints | Still | Random, seed: int) -> CurvePath | StillPath:
    """The motion of one world-file path."""
    if isinstance(path, Still):
        return StillPath(path)
    if isinstance(path, Loop):
        a = np.linspace(0.0, 2.0 * math.pi, 1441)[:-1]
        a = path.phase - a if path.clockwise else path.phase + a
        pts = np.stack([path.centre[0] + path.radii[0] * np.cos(a), path.centre[1] + path.radii[1] * np.sin(a)], axis=1)
        return CurvePath(pts, path.speed, True, [tuple(s) for s in path.stops])
    if isinstance(path, Waypoints):
        pts = _chaikin(np.asarray(path.points, dtype=float), path.loop)
        return CurvePath(pts, path.speed, path.loop, [tuple(s) for s in path.stops])
    rng = np.random.default_rng(seed + path.seed)
    x0, y0, x1, y1 = path.region
    pts = np.stack([rng.uniform(x0, x1, path.points), rng.uniform(y0, y1, path.points)], axis=1)
    c = pts.mean(axis=0)
    pts = pts[np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]))]
    return CurvePath(_chaikin(pts, True), path.speed, True, [])
