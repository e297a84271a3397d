"""The fake board's RC override table, output mixing and motors: pure, fed the time.

Written from the fact sheet (sections 5.2, 5.3, 5.5, 10), ArduPilot's own
arithmetic where the sheet leaves it open (RC dead zone, skid mixing,
cited in place), and checked against the recorded ArduPilot Rover SITL
session (/work/shared/data/traces/mavlink/ardurover-skid-sitl-session.jsonl):
throttle 1800 us in gave 1785/1785 out after a ramp of 50 us per 0.1 s,
steering 1700 us gave 1680/1320 at once, and the rover settled at 2.28 m/s
at 57 % throttle. A pulse inside the 30 us dead zone around trim moves
nothing, and the throttle is a share of the vehicle's top speed, not m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

TRIM = 1500  # SERVOn_TRIM / RCn_TRIM default [ArduPilot SRV_Channel.cpp, RC_Channel.cpp]
# RC input the SITL board reported with no pilot (RC_CHANNELS in the trace): channels 1-8.
RECEIVER_DEFAULT = (1500, 1500, 1500, 1500, 1800, 1000, 1000, 1800)
# The trace's SITL runs its RC inputs and motor outputs over 1000..2000 us (1925 out; 1800 in gave
# 57 % throttle), wider than the 1100..1900 defaults of a real board.
OUT_MIN, OUT_MAX = 1000, 2000
RC_DEAD_ZONE = 30  # RCn_DZ around trim [issue 10: ArduPilot's 30 us default]; the trace fits it exactly:
#                    throttle 1800 -> 100 * (1800 - 1530) / (2000 - 1530) = 57 % -> 1785 out,
#                    steering 1700 -> 4500 * 170 / 470 = 1627 cdeg -> 36 % -> 1680 / 1320 out
STEERING_HIGH = 4500  # the steering channel's angle range, centidegrees [ArduPilot Rover RC set_angle]
THROTTLE_HIGH = 100   # the throttle channel's range, percent
THROTTLE_SLEW = 100.0  # MOT_SLEWRATE, % of full throttle per s (trace: 50 us per 100 ms of a 500 us span)
# The vehicle's speed scale: ArduPilot takes CRUISE_SPEED m/s to need CRUISE_THROTTLE % [ArduPilot
# Rover/Parameters.cpp, defaults 2 m/s at 50 %]; the SITL rover matches it (2.28 m/s at 57 % in the trace).
CRUISE_SPEED = 2.0
CRUISE_THROTTLE = 50.0


@dataclass(frozen=True)
class RcInput:
    """One RC input channel's calibration on the board (RCn_MIN / TRIM / MAX / DZ)."""

    min: int = OUT_MIN
    trim: int = TRIM
    max: int = OUT_MAX
    dead_zone: int = RC_DEAD_ZONE

    def angle(self, pwm: int, high: int) -> int:
        """-high..high from a pulse, nothing within `dead_zone` of trim, integer maths as the firmware's
        RC_Channel::pwm_to_angle_dz_trim [ArduPilot libraries/RC_Channel/RC_Channel.cpp]."""
        pwm = min(max(int(pwm), self.min), self.max)
        hi, lo = self.trim + self.dead_zone, self.trim - self.dead_zone
        if pwm > hi and self.max != hi:
            return int(high * (pwm - hi) / (self.max - hi))
        if pwm < lo and lo != self.min:
            return int(high * (pwm - lo) / (lo - self.min))
        return 0


@dataclass(frozen=True)
class ServoOutput:
    """One motor output's SERVOn_MIN / TRIM / MAX: a fraction -1..1 of full throttle to a pulse."""

    min: int = OUT_MIN
    trim: int = TRIM
    max: int = OUT_MAX

    def pwm(self, fraction: float) -> int:
        f = max(-1.0, min(1.0, fraction))
        # the offset from trim is truncated toward zero, as the firmware's integer arithmetic does, so
        # equal and opposite commands give equal and opposite pulses
        return self.trim + int(f * ((self.max - self.trim) if f >= 0 else (self.trim - self.min)))

    def fraction(self, pwm: int) -> float:
        d = pwm - self.trim
        span = (self.max - self.trim) if d >= 0 else (self.trim - self.min)
        return max(-1.0, min(1.0, d / span)) if span > 0 else 0.0


@dataclass
class OverrideTable:
    """RC_CHANNELS_OVERRIDE state per channel with its per-channel expiry [sheet 5.2]."""

    timeout: float = 3.0  # RC_OVERRIDE_TIME: -1 never expires, 0 disables overrides
    values: dict[int, tuple[int, float]] = field(default_factory=dict)

    def apply(self, chans: list[int], now: float) -> None:
        """`chans` = chan1_raw..chan18_raw as received."""
        if self.timeout == 0:
            return
        for i, v in enumerate(chans, start=1):
            if i <= 8:
                if v == 65535:  # ignore: keep previous override, timer not refreshed
                    continue
                if v == 0:  # release to the receiver
                    self.values.pop(i, None)
                    continue
            else:
                if v in (0, 65535):
                    continue
                if v == 65534:
                    self.values.pop(i, None)
                    continue
            self.values[i] = (int(v), now)

    def active(self, ch: int, now: float) -> int | None:
        item = self.values.get(ch)
        if item is None:
            return None
        v, t = item
        if self.timeout > 0 and now - t >= self.timeout:
            del self.values[ch]
            return None
        return v

    def clear(self) -> None:
        self.values.clear()


@dataclass
class SkidMixer:
    """ArduPilot Rover MANUAL-mode skid steering: RC in through the dead zone, slewed throttle, direct
    steering, left = throttle + steering, right = throttle - steering, both scaled back together when
    they saturate (AP_MotorsUGV output_skid_steering, MOT_STR_THR_MIX 0.5: a fair share)."""

    throttle_in: RcInput = field(default_factory=RcInput)
    steering_in: RcInput = field(default_factory=RcInput)
    left_out: ServoOutput = field(default_factory=ServoOutput)
    right_out: ServoOutput = field(default_factory=ServoOutput)
    slew: float = THROTTLE_SLEW
    throttle: float = 0.0  # percent after the slew
    steering: int = 0      # centidegrees

    def step(self, rc_throttle: int, rc_steering: int, active: bool, dt: float) -> tuple[int, int]:
        """(left_us, right_us) on outputs 1 and 3 after `dt` seconds; inactive (disarmed/HOLD) = trim."""
        if not active:
            self.throttle, self.steering = 0.0, 0
            return self.left_out.trim, self.right_out.trim
        target = float(self.throttle_in.angle(rc_throttle, THROTTLE_HIGH))
        step = self.slew * max(dt, 0.0)
        self.throttle += max(-step, min(step, target - self.throttle))
        self.steering = self.steering_in.angle(rc_steering, STEERING_HIGH)
        thr, steer = self.throttle / 100.0, self.steering / STEERING_HIGH
        total = abs(thr) + abs(steer)
        if total > 1.0:
            thr, steer = thr / total, steer / total
        return self.left_out.pwm(thr + steer), self.right_out.pwm(thr - steer)


@dataclass
class MotorModel:
    """Pulse width -> wheel surface speed of one side (m/s), as a reversible ESC / H-bridge does."""

    speed_per_us: float = 0.00125  # 400 us beyond trim = 0.5 m/s
    deadband_us: int = 0
    inverted: bool = False

    def speed(self, us: int) -> float:
        if us <= 0:  # no pulses: the ESC stops
            return 0.0
        d = us - TRIM
        if abs(d) <= self.deadband_us:
            return 0.0
        s = math.copysign(abs(d) - self.deadband_us, d) * self.speed_per_us
        return -s if self.inverted else s
