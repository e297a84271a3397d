"""The simulated robot's body and camera head, and what a device fake may ask of the world.

Byte-level firmware fakes (P2OS, Kobuki, MAVLink board, VISCA camera) move a
`DiffDriveBody` and a `CameraHead` and read sensors through `WorldView`;
the full simulated world (`fakes.world`) implements `WorldView`, and
`EmptyWorld` stands in when a fake runs on its own (`robot fake ...`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def _approach(current: float, target: float, max_step: float) -> float:
    if target > current:
        return min(target, current + max_step)
    return max(target, current - max_step)


@dataclass
class DiffDriveBody:
    """A differential-drive (unicycle) body with acceleration limits, integrated exactly per step.

    Commands are body velocities (v m/s, w rad/s) or wheel speeds; the body
    slews toward the command at `max_accel` / `max_angular_accel`. Wheel
    travel is accumulated per side so fakes can report encoder ticks.
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    v: float = 0.0
    w: float = 0.0
    wheel_base: float = 0.33
    radius: float = 0.2
    max_v: float = 1.5
    max_w: float = 4.0
    max_accel: float = 1.0
    max_angular_accel: float = 4.0
    cmd_v: float = 0.0
    cmd_w: float = 0.0
    left_travel: float = 0.0
    right_travel: float = 0.0
    blocked: bool = False  # set by the world when the body is pressed against an obstacle ahead
    blocked_rear: bool = False  # ... and behind

    def command(self, v: float, w: float) -> None:
        self.cmd_v = max(-self.max_v, min(self.max_v, v))
        self.cmd_w = max(-self.max_w, min(self.max_w, w))

    def command_wheels(self, left: float, right: float) -> None:
        """Wheel surface speeds in m/s."""
        self.command((left + right) / 2.0, (right - left) / self.wheel_base)

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        half = self.w * self.wheel_base / 2.0
        return self.v - half, self.v + half

    def step(self, dt: float) -> None:
        if dt <= 0:
            return
        self.v = _approach(self.v, self.cmd_v, self.max_accel * dt)
        self.w = _approach(self.w, self.cmd_w, self.max_angular_accel * dt)
        v = 0.0 if (self.blocked and self.v > 0) or (self.blocked_rear and self.v < 0) else self.v
        w = self.w
        if abs(w) < 1e-9:
            self.x += v * dt * math.cos(self.theta)
            self.y += v * dt * math.sin(self.theta)
        else:
            th2 = self.theta + w * dt
            self.x += v / w * (math.sin(th2) - math.sin(self.theta))
            self.y -= v / w * (math.cos(th2) - math.cos(self.theta))
        self.theta = wrap_angle(self.theta + w * dt)
        half = w * self.wheel_base / 2.0
        self.left_travel += (v - half) * dt
        self.right_travel += (v + half) * dt


@dataclass
class CameraHead:
    """A camera's mounting and its pan/tilt/zoom, moved by a PTZ fake or fixed."""

    height: float = 0.5
    forward: float = 0.0  # m ahead of the body centre
    pan: float = 0.0
    tilt: float = 0.0
    zoom: float = 0.0  # 0 wide .. 1 tele
    moving: bool = False


class WorldView(Protocol):
    """What a device fake may read from (or do to) the world it lives in."""

    body: DiffDriveBody
    head: CameraHead

    def raycast(self, x: float, y: float, angle: float, max_range: float) -> float | None:
        """Distance from (x, y) along `angle` (world frame) to the first obstacle or wall, None if beyond max_range."""
        ...

    def contacts(self) -> tuple[float, ...]:
        """Bearings (robot frame, rad) at which the body touches an obstacle right now."""
        ...

    def cliff_at(self, x: float, y: float) -> bool:
        """True where the floor drops away."""
        ...

    def step(self, dt: float) -> None: ...


class EmptyWorld:
    """An open floor with nothing on it: for a fake that runs on its own."""

    def __init__(self, body: DiffDriveBody | None = None, head: CameraHead | None = None) -> None:
        self.body = body or DiffDriveBody()
        self.head = head or CameraHead()

    def raycast(self, x: float, y: float, angle: float, max_range: float) -> float | None:
        return None

    def contacts(self) -> tuple[float, ...]:
        return ()

    def cliff_at(self, x: float, y: float) -> bool:
        return False

    def active_faults(self, now: float | None = None) -> set[tuple[str, str]]:
        return set()

    def step(self, dt: float) -> None:
        self.body.step(dt)
