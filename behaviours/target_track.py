"""The followed target's track in the world (odometry) frame: where it is and how it moves.

Why: a target hidden while it moves is not where it vanished. From the
body's odometry pose and the camera's bearing and range, each sighting
gives a point in the odometry frame; smoothing those points and their
differences gives a position and a velocity that keep meaning while the
body turns and drives, so the follower can drive toward where the target
should be now, and search first on the side it was heading for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackPoint:
    """Predicted target position (m, odometry frame) and velocity (m/s)."""

    x: float
    y: float
    vx: float
    vy: float

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)


class TargetTrack:
    """First-order smoothed position and velocity from sightings (body pose + bearing + range)."""

    def __init__(self, position_filter: float = 0.15, velocity_filter: float = 0.4, max_gap: float = 0.5,
                 max_speed: float = math.inf) -> None:
        self.position_filter = position_filter  # s, smoothing of the measured point (range noise)
        self.velocity_filter = velocity_filter  # s, smoothing of the velocity
        self.max_gap = max_gap  # s: a longer gap between sightings restarts the velocity estimate
        # m/s: a prediction never moves faster (a range that jumps, as a half-hidden target's or a wrong
        # blob's does, makes a velocity no target has; the follower sets its own top speed's reach here)
        self.max_speed = max_speed
        self.x = self.y = 0.0
        self.vx = self.vy = 0.0
        self.stamp: float | None = None
        self.samples = 0
        self._jumping_since: float | None = None  # first of a run of sightings far from the track

    def reset(self) -> None:
        self.stamp, self.samples = None, 0
        self.vx = self.vy = 0.0
        self._jumping_since = None

    @staticmethod
    def jump_gate(distance: float, dt: float, max_speed: float) -> float:
        """How far (m) a sighting may land from the predicted position and still be the same target: range
        noise grows with the range (0.3 of it), plus 0.3 m, plus what the target could have moved since."""
        reach = max_speed * dt if math.isfinite(max_speed) else 2.0 * dt
        return 0.3 + 0.3 * distance + reach

    @staticmethod
    def _alpha(dt: float, tau: float) -> float:
        return dt / (tau + dt) if tau > 0 else 1.0

    def observe(self, stamp: float, body_x: float, body_y: float, body_theta: float, bearing: float,
                distance: float) -> bool:
        """One sighting: the body's pose when the frame was taken and the target's bearing (rad) and range (m).

        Returns False when the sighting is not taken: its point lies farther from where the track predicts
        the target than the target could have gone (`jump_gate`). A range jump is what a target cut by the
        frame's edge, or half hidden, gives (a person's shirt ranged by its width reads 2-15 m at 0.5 m), not
        a target that moved; a run of such sightings lasting `max_gap` s restarts the track there (the
        track, not the sightings, was wrong)."""
        a = body_theta + bearing
        mx, my = body_x + distance * math.cos(a), body_y + distance * math.sin(a)
        if self.stamp is None or stamp - self.stamp > self.max_gap:
            self._restart(stamp, mx, my)
            return True
        dt = stamp - self.stamp
        if dt <= 0:
            return True
        px, py = self.x + self.vx * dt, self.y + self.vy * dt  # predict, then correct toward the sighting
        if self.samples >= 3 and math.hypot(mx - px, my - py) > self.jump_gate(distance, dt, self.max_speed):
            if self._jumping_since is None:
                self._jumping_since = stamp
            if stamp - self._jumping_since < self.max_gap:
                return False
            self._restart(stamp, mx, my)
            return True
        self._jumping_since = None
        ap = self._alpha(dt, self.position_filter)
        nx, ny = px + ap * (mx - px), py + ap * (my - py)
        av = self._alpha(dt, self.velocity_filter)
        self.vx += av * ((nx - self.x) / dt - self.vx)
        self.vy += av * ((ny - self.y) / dt - self.vy)
        self.x, self.y, self.stamp = nx, ny, stamp
        self.samples += 1
        return True

    def _restart(self, stamp: float, x: float, y: float) -> None:
        self.x, self.y, self.vx, self.vy = x, y, 0.0, 0.0
        self.stamp, self.samples = stamp, 1
        self._jumping_since = None

    @property
    def valid(self) -> bool:
        return self.stamp is not None

    def predict(self, now: float, horizon: float) -> TrackPoint:
        """Where the target should be at `now`, extrapolating for at most `horizon` s past the last sighting."""
        dt = 0.0 if self.stamp is None else min(max(0.0, now - self.stamp), horizon)
        # too few sightings for a velocity: the last position only
        vx, vy = (self.vx, self.vy) if self.samples >= 3 else (0.0, 0.0)
        speed = math.hypot(vx, vy)
        if speed > self.max_speed:
            vx, vy = vx * self.max_speed / speed, vy * self.max_speed / speed
        return TrackPoint(self.x + vx * dt, self.y + vy * dt, vx, vy)
