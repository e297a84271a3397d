"""The building's moving parts over time: robots (patrolling or driven), people, lights, camera faults.

Everything is a function of the simulated time given to `step`, and of the
seed; nothing reads a clock. `state()` is a plain dict (JSON-able), so a
renderer in another process draws the same world from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from fakes.building.spec import BuildingSpec, RobotSpec


def _along(points: tuple[tuple[float, float], ...], s: float) -> tuple[float, float, float]:
    """Position and direction at arc length s along the closed polyline."""
    pts = list(points) + [points[0]]
    segs = [(pts[i], pts[i + 1], math.dist(pts[i], pts[i + 1])) for i in range(len(points))]
    total = sum(d for _, _, d in segs)
    if total == 0:
        return points[0][0], points[0][1], 0.0
    s = s % total
    for a, b, d in segs:
        if s <= d and d > 0:
            f = s / d
            return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0])
        s -= d
    a, b, _ = segs[-1]
    return b[0], b[1], math.atan2(b[1] - a[1], b[0] - a[0])


@dataclass
class RobotBody:
    spec: RobotSpec
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    v: float = 0.0
    w: float = 0.0
    driven: bool = False  # True once a behaviour commands it (navigation); else it patrols
    travelled: float = 0.0


@dataclass
class BuildingWorld:
    spec: BuildingSpec
    t: float = 0.0
    robots: dict[str, RobotBody] = field(default_factory=dict)
    killed_now: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for r in self.spec.robots:
            x, y, th = _along(r.waypoints, 0.0)
            self.robots[r.name] = RobotBody(r, x, y, th)

    # -- geometry ------------------------------------------------------------------------
    def blocked(self, x: float, y: float, margin: float = 0.0) -> bool:
        if not (margin <= x <= self.spec.width - margin and margin <= y <= self.spec.depth - margin):
            return True
        return any(b.x0 - margin < x < b.x1 + margin and b.y0 - margin < y < b.y1 + margin for b in self.spec.blocks)

    def raycast(self, x: float, y: float, angle: float, max_range: float, step: float = 0.05) -> float | None:
        """Distance to the first block or outer wall along a ray; None beyond max_range."""
        c, s = math.cos(angle), math.sin(angle)
        d = step
        while d <= max_range:
            if self.blocked(x + d * c, y + d * s):
                return d
            d += step
        return None

    # -- control -------------------------------------------------------------------------
    def command(self, robot: str, v: float, w: float) -> None:
        """Drive a robot by body velocity from now on (it stops patrolling)."""
        body = self.robots[robot]
        body.driven = True
        body.v, body.w = v, w

    def step(self, dt: float) -> None:
        self.t += dt
        for body in self.robots.values():
            if body.driven:
                th = body.theta + body.w * dt
                nx = body.x + body.v * dt * math.cos(th)
                ny = body.y + body.v * dt * math.sin(th)
                body.theta = math.atan2(math.sin(th), math.cos(th))
                if not self.blocked(nx, ny, body.spec.radius):
                    body.travelled += math.hypot(nx - body.x, ny - body.y)
                    body.x, body.y = nx, ny
            else:
                s = max(0.0, self.t - body.spec.start_delay) * body.spec.speed
                body.x, body.y, body.theta = _along(body.spec.waypoints, s)

    # -- what the cameras see ------------------------------------------------------------
    def kill(self, name: str) -> None:
        """Fault injected now (besides the world file's killed_at): the camera dies."""
        self.killed_now[name] = self.t

    def camera_alive(self, name: str) -> bool:
        if name in self.killed_now:
            return False
        cam = next(c for c in self.spec.cameras if c.name == name)
        return cam.killed_at is None or self.t < cam.killed_at

    def camera_yaw(self, name: str) -> float:
        cam = next(c for c in self.spec.cameras if c.name == name)
        moved = cam.moved_at is not None and self.t >= cam.moved_at
        return cam.yaw + (cam.move_yaw if moved else 0.0)

    def people(self) -> list[dict]:
        out = []
        for p in self.spec.people:
            x, y, th = _along(p.waypoints, self.t * p.speed) if len(p.waypoints) > 1 else (*p.waypoints[0], 0.0)
            waving = (p.wave_from is not None and self.t >= p.wave_from
                      and (p.wave_until is None or self.t < p.wave_until))
            out.append({"name": p.name, "x": x, "y": y, "theta": th, "colour": list(p.colour), "waving": waving})
        return out

    def lights(self) -> list[dict]:
        out = []
        for i, l in enumerate(self.spec.lights):
            on = True
            if l.blink > 0:
                phase = (self.t * l.blink + 0.37 * i + 0.1 * self.spec.seed) % 1.0
                on = phase < 0.5
            if on:
                out.append({"colour": l.colour, "x": l.x, "y": l.y, "z": l.z, "length": l.length,
                            "width": l.width, "angle": l.angle})
        return out

    def partitioned(self, a: str, b: str) -> bool:
        """True while a network partition separates cameras a and b."""
        for p in self.spec.partitions:
            if p.at <= self.t < p.until and ((a in p.group) != (b in p.group)):
                return True
        return False

    def state(self) -> dict:
        """The world as plain data, for a renderer here or in another process."""
        return {
            "t": self.t,
            "robots": [{"name": n, "x": b.x, "y": b.y, "theta": b.theta} for n, b in self.robots.items()],
            "people": self.people(),
            "lights": self.lights(),
            "cameras": {c.name: {"alive": self.camera_alive(c.name), "yaw": self.camera_yaw(c.name)}
                        for c in self.spec.cameras},
        }
