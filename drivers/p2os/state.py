"""Turns a stream of SIPs into BaseStates: wrap-safe odometry, bumpers, stall bits, sonar, battery.

Odometry follows ARIA's processMotorPacket (sheet section 5.1): XPOS/YPOS
are used by their low 15 bits and integrated by differences, a jump of more
than 0x1000 units being read as a wrap; heading by differences modulo 4096
units, so both 0..4095 and -2048..2047 firmware conventions work. The pose is
reported in a frame whose origin is where the robot was at the first SIP, so
a session starts at (0, 0, 0) whatever the firmware's counters held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from drivers.p2os.codec import Sip
from drivers.p2os.models import SONAR_MAX_RANGE, PioneerModel

SONAR_STALE = 1.0  # s; each disc of an 8-disc array fires every 0.32 s (SonarCycle 40 ms)
from core.types import BaseState, Pose2D, RangeReading

POS_MASK = 0x7FFF  # 15-bit position counters
POS_WRAP = 0x8000
POS_JUMP = 0x1000  # a larger step between two SIPs is a wrap, not motion (ARIA)
TH_UNITS = 4096  # THPOS units per revolution on P2/P3 (sheet section 6)


def wrap_pi(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def wrap_delta(new: int, old: int) -> int:
    """Signed 15-bit difference new - old, undoing a counter wrap."""
    d = (new & POS_MASK) - (old & POS_MASK)
    if d > POS_JUMP:
        d -= POS_WRAP
    elif d < -POS_JUMP:
        d += POS_WRAP
    return d


def heading_delta(new: int, old: int) -> int:
    """Signed THPOS difference in (-2048, 2048] units."""
    d = (new - old) % TH_UNITS
    return d - TH_UNITS if d > TH_UNITS // 2 else d


@dataclass
class StateTracker:
    """Accumulates SIPs into a BaseState; one per connection (reset on reconnect)."""

    model: PioneerModel
    front_bumpers: int = 5
    rear_bumpers: int = 5
    x_mm: float = 0.0  # in the firmware's odometry frame, relative to the first SIP
    y_mm: float = 0.0
    th_units: int = 0  # accumulated heading units since the first SIP
    sips: int = 0
    _last: Sip | None = None
    _ranges: dict[int, tuple[float | None, float]] = field(default_factory=dict)  # disc -> (range, when)
    _th0: float = 0.0

    def reset(self) -> None:
        self.x_mm = self.y_mm = 0.0
        self.th_units = 0
        self.sips = 0
        self._last = None
        self._ranges.clear()

    def update(self, sip: Sip, now: float, extra: dict | None = None) -> BaseState:
        m = self.model
        last = self._last
        if last is None:
            self._th0 = sip.thpos * m.angle_conv
        else:
            self.x_mm += wrap_delta(sip.xpos, last.xpos) * m.dist_conv
            self.y_mm += wrap_delta(sip.ypos, last.ypos) * m.dist_conv
            self.th_units += heading_delta(sip.thpos, last.thpos)
        self._last = sip
        self.sips += 1
        # Rotate the firmware-frame displacement so the session starts facing theta = 0.
        c, s = math.cos(-self._th0), math.sin(-self._th0)
        x = (c * self.x_mm - s * self.y_mm) / 1000.0
        y = (s * self.x_mm + c * self.y_mm) / 1000.0
        theta = wrap_pi(self.th_units * m.angle_conv)

        left = sip.lvel * m.vel_conv
        right = sip.rvel * m.vel_conv
        v = (left + right) / 2000.0
        if sip.rotvel is not None and (sip.rotvel != 0 or left == right):
            w = math.radians(sip.rotvel / 10.0)
        else:
            w = (right - left) / 2.0 * m.diff_conv

        for num, rng in sip.sonars:
            if num < len(m.sonar_ring):
                dist = rng * m.range_conv / 1000.0
                self._ranges[num] = (None if dist >= SONAR_MAX_RANGE or dist <= 0.0 else dist, now)
        # a reading not refreshed for SONAR_STALE s (sonar switched off, a disc that stopped firing) is
        # dropped rather than kept forever as if it were current
        for num in [n for n, (_, t) in self._ranges.items() if now - t > SONAR_STALE]:
            del self._ranges[num]
        ranges = tuple(
            RangeReading(angle=math.radians(th), distance=self._ranges[i][0], x=px / 1000.0, y=py / 1000.0,
                         max_range=SONAR_MAX_RANGE, fov=math.radians(30.0))
            for i, (px, py, th) in enumerate(m.sonar_ring) if i in self._ranges)

        sb = sip.stallbump
        front = tuple(bool(sb & (1 << (9 + i))) for i in range(min(self.front_bumpers, 7)))
        rear = tuple(bool(sb & (1 << (1 + i))) for i in range(min(self.rear_bumpers, 7)))
        volts = sip.battery_x10 / 10.0 if sip.battery_x10 else sip.battery / 10.0
        soc = sip.state_of_charge / 100.0 if sip.state_of_charge else None
        info = {
            "sonar_arrays_enabled": (sip.flags >> 1) & 0x0F,
            "estop_pressed": bool(sip.flags & (1 << 5)),
            "ledge": bool(sip.flags & (3 << 7)),
            "compass_deg": sip.compass * 2,
            "moving": sip.moving,
            "raw_pos": (sip.xpos & POS_MASK, sip.ypos & POS_MASK, sip.thpos),
            "digin": sip.digin,
        }
        if sip.temperature is not None and sip.temperature != -127:
            info["temperature_c"] = sip.temperature
        if extra:
            info.update(extra)
        return BaseState(
            timestamp=now, pose=Pose2D(x, y, theta), v=v, w=w, bumpers=front + rear, ranges=ranges,
            battery_voltage=volts, battery_fraction=soc, motors_enabled=bool(sip.flags & 1),
            stalled=(bool(sb & 1), bool(sb & 0x100)), pose_source="odometry", extra=info)
