"""ArduPilot Rover's own scale for pilot input and motor output, read from the board's parameters. Pure maths.

ArduPilot Rover in MANUAL does not take the throttle channel as a speed. It
reads each RC pulse through a dead zone around trim into a whole number:
percent of full throttle for the throttle channel, centidegrees (of 4500)
for steering [ArduPilot libraries/RC_Channel/RC_Channel.cpp,
`pwm_to_angle_dz_trim`]; it mixes them into the two motor outputs
(left = throttle + steering, right = throttle - steering, shared out fairly
when they saturate [ArduPilot Rover/AP_MotorsUGV.cpp]); and the vehicle's
speed at a throttle is what its motors give. The board's own estimate of
that, the one its speed controller starts from, is CRUISE_SPEED m/s at
CRUISE_THROTTLE % [ArduPilot Rover/Parameters.cpp; defaults 2 m/s, 50 %],
so full output is CRUISE_SPEED / CRUISE_THROTTLE x 100 m/s. (The recorded
SITL rover: 1800 us in, 57 %, 2.28 m/s; /work/shared/data/traces/mavlink.)

A pulse inside the dead zone moves nothing, and the first pulse beyond it
that moves anything is the one whose whole percent is 1, some microseconds
further out; a driver that treats the channel as "neutral + dead band + m/s
per us" drives several times too fast and stalls in the dead zone when it
slows down. `BoardMixer` asks for what the board can give: the nearest
pulse to each wanted value, and the remainder carried to the next command
(error diffusion), so the mean speed is the one asked even where one whole
percent is a coarse step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.mavlink_pwm.config import ChannelCalibration

THROTTLE_HIGH = 100    # Rover's throttle channel: -100..100 percent
STEERING_HIGH = 4500   # Rover's steering channel: -4500..4500 centidegrees


def param_names(channel: int, output: bool = False) -> tuple[str, ...]:
    """The board parameters that calibrate RC input `channel` (RCn_*) or motor output `channel` (SERVOn_*)."""
    if output:
        return (f"SERVO{channel}_MIN", f"SERVO{channel}_TRIM", f"SERVO{channel}_MAX")
    return (f"RC{channel}_MIN", f"RC{channel}_TRIM", f"RC{channel}_MAX", f"RC{channel}_DZ")


SPEED_PARAMS = ("CRUISE_SPEED", "CRUISE_THROTTLE")


@dataclass(frozen=True)
class RcScale:
    """One RC input as the board reads it: RCn_MIN / TRIM / MAX / DZ, and the range it maps onto."""

    min: int
    trim: int
    max: int
    dead_zone: int
    high: int

    def __post_init__(self) -> None:
        if not (self.dead_zone >= 0 and self.min < self.trim - self.dead_zone and self.trim + self.dead_zone < self.max):
            raise ValueError(f"RC calibration min {self.min}, trim {self.trim}, max {self.max}, dead zone "
                             f"{self.dead_zone}: expected min < trim - dz and trim + dz < max")

    def value(self, pwm: int) -> int:
        """What the board makes of a pulse (integer arithmetic as the firmware does it)."""
        pwm = min(max(int(pwm), self.min), self.max)
        hi, lo = self.trim + self.dead_zone, self.trim - self.dead_zone
        if pwm > hi:
            return int(self.high * (pwm - hi) / (self.max - hi))
        if pwm < lo:
            return int(self.high * (pwm - lo) / (lo - self.min))
        return 0

    def nearest_pulse(self, want: float) -> int:
        """The pulse whose value is nearest `want` (-high..high); 0 gives trim, and a non-zero `want` that
        rounds to nothing still gives trim: the caller carries the remainder."""
        if not math.isfinite(want):
            return self.trim  # min/max would pass NaN through as full output: a pulse nobody decided is trim
        want = max(-self.high, min(self.high, want))
        if want == 0:
            return self.trim
        hi, lo = self.trim + self.dead_zone, self.trim - self.dead_zone
        if want > 0:
            centre = hi + want * (self.max - hi) / self.high
            candidates = range(max(hi, math.floor(centre) - 1), min(self.max, math.ceil(centre) + 2) + 1)
        else:
            centre = lo + want * (lo - self.min) / self.high
            candidates = range(max(self.min, math.floor(centre) - 2), min(lo, math.ceil(centre) + 1) + 1)
        best = min(candidates, key=lambda p: (abs(self.value(p) - want), abs(p - self.trim)))
        return best if self.value(best) != 0 else self.trim


@dataclass(frozen=True)
class BoardScale:
    """What the board's parameters say about pulses in and speed out."""

    throttle: RcScale
    steering: RcScale
    output_min: int
    output_trim: int
    output_max: int
    full_speed: float  # m/s of a wheel at full output (CRUISE_SPEED / CRUISE_THROTTLE x 100)

    @classmethod
    def from_params(cls, params: dict[str, float], throttle_ch: int, steering_ch: int,
                    left_out: int, right_out: int) -> "BoardScale":
        """From PARAM_VALUEs by name; raises KeyError naming what is missing, ValueError for nonsense."""
        need = param_names(throttle_ch) + param_names(steering_ch) + param_names(left_out, True) + SPEED_PARAMS
        missing = [n for n in need if n not in params]
        if missing:
            raise KeyError(", ".join(missing))
        p = {k: params[k] for k in need}
        cruise_speed, cruise_throttle = float(p["CRUISE_SPEED"]), float(p["CRUISE_THROTTLE"])
        if not (cruise_speed > 0 and 0 < cruise_throttle <= 100):
            raise ValueError(f"CRUISE_SPEED {cruise_speed} m/s at CRUISE_THROTTLE {cruise_throttle} % gives no "
                             "speed scale (expected both > 0, the throttle at most 100)")

        def rc(ch: int, high: int) -> RcScale:
            return RcScale(int(p[f"RC{ch}_MIN"]), int(p[f"RC{ch}_TRIM"]), int(p[f"RC{ch}_MAX"]),
                           int(p[f"RC{ch}_DZ"]), high)

        lo, trim, hi = (int(p[n]) for n in param_names(left_out, True))
        if not lo < trim < hi:
            raise ValueError(f"SERVO{left_out}_MIN/TRIM/MAX {lo}/{trim}/{hi}: expected min < trim < max")
        return cls(rc(throttle_ch, THROTTLE_HIGH), rc(steering_ch, STEERING_HIGH), lo, trim, hi,
                   cruise_speed / (cruise_throttle / 100.0))

    def output_calibration(self, channel: int) -> ChannelCalibration:
        """A motor output's read-back calibration (SERVO_OUTPUT_RAW -> wheel m/s), for dead reckoning."""
        return ChannelCalibration(channel=channel, neutral_us=self.output_trim, deadband_us=0,
                                  min_us=self.output_min, max_us=self.output_max,
                                  speed_per_us=self.full_speed / (self.output_max - self.output_trim))

    def speeds(self, throttle_us: int, steering_us: int, wheel_base: float) -> tuple[float, float]:
        """(v m/s, w rad/s) the board gives for these pulses: its whole values, its skid mix, its scale."""
        t = self.throttle.value(throttle_us) / THROTTLE_HIGH
        s = self.steering.value(steering_us) / STEERING_HIGH
        total = abs(t) + abs(s)
        if total > 1.0:
            t, s = t / total, s / total
        left, right = (t + s) * self.full_speed, (t - s) * self.full_speed
        return (left + right) / 2.0, (right - left) / wheel_base

    def describe(self) -> str:
        t = self.throttle
        return (f"throttle RC {t.min}/{t.trim}/{t.max} us, dead zone {t.dead_zone} us, "
                f"steering dead zone {self.steering.dead_zone} us, full output {self.full_speed:.2f} m/s")


class BoardMixer:
    """(v m/s, w rad/s) -> (throttle_us, steering_us) that an ArduPilot skid-steer Rover in MANUAL honours.

    Steering above trim turns clockwise (right), ArduPilot's convention, so it is fed -w. Each wanted value
    is rounded to what the board can express and the remainder is carried into the next call while the
    sign holds, so a speed between two whole percents comes out right on average.

    With `max_v`/`max_w`, no single command may put the wheels past them: where the rounding (or
    the carry) lands beyond a limit, the channel that overshoots its ask most steps towards trim one
    microsecond at a time until the board's speeds are within (at the limits this rounds toward zero;
    the mean there is a little under the ask, never over).
    """

    def __init__(self, scale: BoardScale, wheel_base: float, max_v: float | None = None,
                 max_w: float | None = None) -> None:
        self.scale = scale
        self.wheel_base = wheel_base
        self.max_v = max_v
        self.max_w = max_w
        self._carry = [0.0, 0.0]
        self._sign = [0, 0]

    def wanted(self, v: float, w: float) -> tuple[float, float]:
        """Throttle percent and steering centidegrees for (v, w), before rounding."""
        s = self.scale
        thr = v / s.full_speed * THROTTLE_HIGH
        steer = -w * self.wheel_base / (2.0 * s.full_speed) * STEERING_HIGH
        total = abs(thr) / THROTTLE_HIGH + abs(steer) / STEERING_HIGH
        if total > 1.0:  # keep the curvature: the board would share it out the same way
            thr, steer = thr / total, steer / total
        return thr, steer

    def channels(self, v: float, w: float) -> tuple[int, int]:
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError(f"drive command must be finite, got v={v!r} w={w!r}")
        rcs = (self.scale.throttle, self.scale.steering)
        wants = self.wanted(v, w)
        targets, out = [], []
        for i, (want, rc) in enumerate(zip(wants, rcs)):
            carry = self._carry[i]
            sign = (want > 0) - (want < 0)
            if sign != self._sign[i]:
                carry = 0.0  # a stop, or a change of direction: nothing owed
            self._sign[i] = sign
            targets.append(want + carry)
            out.append(rc.nearest_pulse(want + carry))
        self._within_limits(out, wants)
        for i, (want, rc) in enumerate(zip(wants, rcs)):
            owed = (targets[i] - rc.value(out[i])) if want != 0 else 0.0
            step = rc.high / (rc.max - rc.trim - rc.dead_zone) + 1.0  # about one pulse's worth, and a bit
            # what the board cannot give at all is not owed; a non-finite remainder owes nothing (min/max pass NaN)
            self._carry[i] = max(-step, min(step, owed)) if math.isfinite(owed) else 0.0
        return out[0], out[1]

    def _over(self, pulses: list[int]) -> bool:
        v, w = self.scale.speeds(pulses[0], pulses[1], self.wheel_base)
        tol = 1e-9
        return ((self.max_v is not None and abs(v) > self.max_v * (1 + tol))
                or (self.max_w is not None and abs(w) > self.max_w * (1 + tol)))

    def _within_limits(self, pulses: list[int], wants: tuple[float, float]) -> None:
        """Step the most overshooting channel towards trim until the board's speeds are within the limits."""
        rcs = (self.scale.throttle, self.scale.steering)
        for _ in range(4 * sum(rc.max - rc.min for rc in rcs)):  # bounded: each step moves one pulse 1 us
            if not self._over(pulses):
                return
            moving = [i for i in (0, 1) if pulses[i] != rcs[i].trim]
            if not moving:
                return
            # the channel whose whole value overshoots its ask the most (in its own full scale) gives first
            i = max(moving, key=lambda j: (abs(rcs[j].value(pulses[j])) - abs(wants[j])) / rcs[j].high)
            rc = rcs[i]
            pulses[i] += -1 if pulses[i] > rc.trim else 1
            if rc.trim - rc.dead_zone <= pulses[i] <= rc.trim + rc.dead_zone:
                pulses[i] = rc.trim  # inside the dead zone: nothing moves, say so with trim

    def reset(self) -> None:
        self._carry = [0.0, 0.0]
        self._sign = [0, 0]
