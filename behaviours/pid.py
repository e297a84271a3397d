"""A PID controller fit for a robot: output limits, anti-windup and derivative on measurement.

Derivative on measurement (not on error) so a jump in the set point gives
no derivative kick; the derivative is low-pass filtered because image
measurements are noisy; the integral stops growing while the output is
saturated (conditional integration) so the loop does not wind up while a
motor is at its limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.schema import spec


@dataclass
class PidGains:
    """Gains of one loop. Units depend on the loop: output units per unit of error (per second for ki, times s for kd)."""

    kp: float = spec(1.0, ge=0.0, le=100.0, doc="proportional gain")
    ki: float = spec(0.0, ge=0.0, le=100.0, doc="integral gain (per second)")
    kd: float = spec(0.0, ge=0.0, le=100.0, doc="derivative gain (seconds)")
    derivative_filter: float = spec(0.05, ge=0.0, le=5.0, unit="s", doc="time constant of the derivative's low-pass filter")
    integral_limit: float = spec(1.0, ge=0.0, doc="largest |ki * integral| contribution, output units")


class Pid:
    """One PID loop; `update(error_measurement...)` once per tick with the time."""

    def __init__(self, gains: PidGains, out_min: float = -math.inf, out_max: float = math.inf) -> None:
        if out_min > out_max:
            raise ValueError(f"Pid: out_min {out_min} > out_max {out_max}")
        self.g = gains
        self.out_min, self.out_max = out_min, out_max
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self._last_measurement: float | None = None
        self._last_time: float | None = None
        self._d = 0.0
        self.output = 0.0

    def update(self, setpoint: float, measurement: float, now: float) -> float:
        """Control output for this tick. The first call after reset has no derivative and no integral."""
        g = self.g
        error = setpoint - measurement
        dt = 0.0 if self._last_time is None else now - self._last_time
        if dt < 0:
            raise ValueError(f"Pid.update: time went backwards ({now} < {self._last_time})")
        if dt > 0 and self._last_measurement is not None and g.kd > 0:
            raw = -(measurement - self._last_measurement) / dt  # derivative on measurement
            alpha = dt / (g.derivative_filter + dt) if g.derivative_filter > 0 else 1.0
            self._d += alpha * (raw - self._d)
        p = g.kp * error
        d = g.kd * self._d
        trial_integral = self.integral + error * dt
        i = g.ki * trial_integral
        if g.ki > 0 and g.integral_limit >= 0:
            lim = g.integral_limit / g.ki
            trial_integral = max(-lim, min(lim, trial_integral))
            i = g.ki * trial_integral
        unclamped = p + i + d
        out = max(self.out_min, min(self.out_max, unclamped))
        # anti-windup: integrate only when not pushing further into saturation
        saturated_high = unclamped > self.out_max and error > 0
        saturated_low = unclamped < self.out_min and error < 0
        if not (saturated_high or saturated_low):
            self.integral = trial_integral
        self._last_measurement = measurement
        self._last_time = now
        self.output = out
        return out
