"""Wheel odometry from the Kobuki's u16 encoders and s16 gyro heading, with every wrap handled.

Pure (no I/O, no clock): fed one CoreSensors (+ optional inertia) per
packet. Deltas are taken modulo 2^16 and read as s16, as kobuki_core's
diff_drive does (sheet §6, §7.2): at 0.7 m/s a wheel moves ~164 ticks per
20 ms packet, far below the 32768 that would make the sign ambiguous.
"""

from __future__ import annotations

import math

from drivers.kobuki import models
from drivers.kobuki.feedback import CoreSensors, Inertia
from core.types import Pose2D


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def delta_u16(new: int, old: int) -> int:
    """new - old on a 16-bit counter, as a signed step."""
    d = (new - old) & 0xFFFF
    return d - 0x10000 if d >= 0x8000 else d


def delta_cdeg(new: int, old: int) -> int:
    """Heading step in 0.01 deg; the firmware wraps its angle (range UNCONFIRMED), so take the short way round."""
    d = (new - old) % 36000
    return d - 36000 if d > 18000 else d


class Odometry:
    """Integrates the pose (odometry frame = where the robot was at the first packet)."""

    def __init__(self, wheel_base: float = models.WHEEL_BASE, metres_per_tick: float = models.METRES_PER_TICK,
                 use_gyro: bool = True) -> None:
        self.wheel_base = wheel_base
        self.metres_per_tick = metres_per_tick
        self.use_gyro = use_gyro
        self.x = self.y = self.theta = 0.0
        self.v = self.w = 0.0
        self.distance = 0.0  # m travelled by the robot centre (absolute), for bench reports
        self._last: CoreSensors | None = None
        self._last_angle: int | None = None

    @property
    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, wrap_angle(self.theta))

    def rebase(self) -> None:
        """Forget the last reading (after a reconnect) but keep the pose: the next packet is a new baseline."""
        self._last = None
        self._last_angle = None

    def update(self, core: CoreSensors, inertia: Inertia | None = None) -> None:
        last = self._last
        self._last = core
        angle = inertia.angle_cdeg if inertia is not None else None
        last_angle = self._last_angle
        self._last_angle = angle
        if last is None:
            return
        dl = delta_u16(core.left_encoder, last.left_encoder) * self.metres_per_tick
        dr = delta_u16(core.right_encoder, last.right_encoder) * self.metres_per_tick
        ds = (dl + dr) / 2.0
        if self.use_gyro and angle is not None and last_angle is not None:
            dtheta = math.radians(delta_cdeg(angle, last_angle) / 100.0)
        else:
            dtheta = (dr - dl) / self.wheel_base
        mid = self.theta + dtheta / 2.0
        self.x += ds * math.cos(mid)
        self.y += ds * math.sin(mid)
        self.theta = wrap_angle(self.theta + dtheta)
        self.distance += abs(ds)
        dt_ms = delta_u16(core.timestamp_ms, last.timestamp_ms)
        if dt_ms > 0:
            self.v = ds / (dt_ms / 1000.0)
            self.w = dtheta / (dt_ms / 1000.0)
