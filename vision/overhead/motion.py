"""A constant-velocity Kalman filter on the table plane, in metres (one per car).

White-noise acceleration model: between frames the car's velocity may
change by an acceleration of spectral density `accel` (m^2/s^3), which is
what lets it follow starts, stops and turns while smoothing the centroid
noise out of the velocity (R3: velocity noise under 5 mm/s).
"""

from __future__ import annotations

import numpy as np


class CarKalman:
    """State x, y (m), vx, vy (m/s)."""

    def __init__(self, x: float, y: float, t: float, meas_noise: float, accel: float,
                 speed_sigma: float = 0.3) -> None:
        self.s = np.array([x, y, 0.0, 0.0])
        r2 = meas_noise * meas_noise
        self.P = np.diag([r2, r2, speed_sigma ** 2, speed_sigma ** 2])
        self.R = np.eye(2) * r2
        self.q = accel
        self.t = t

    def predict(self, t: float) -> None:
        dt = t - self.t
        if dt <= 0.0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        q = self.q
        a, b, c = q * dt ** 3 / 3.0, q * dt ** 2 / 2.0, q * dt
        Q = np.array([[a, 0, b, 0], [0, a, 0, b], [b, 0, c, 0], [0, b, 0, c]])
        self.s = F @ self.s
        self.P = F @ self.P @ F.T + Q
        self.t = t

    def update(self, x: float, y: float) -> None:
        P = self.P
        S = P[:2, :2] + self.R
        K = P[:, :2] @ np.linalg.inv(S)
        self.s = self.s + K @ (np.array([x, y]) - self.s[:2])
        self.P = P - K @ P[:2, :]

    @property
    def position(self) -> tuple[float, float]:
        return float(self.s[0]), float(self.s[1])

    @property
    def velocity(self) -> tuple[float, float]:
        return float(self.s[2]), float(self.s[3])

    @property
    def position_sigma(self) -> float:
        """One-sigma position uncertainty (m), the larger axis."""
        return float(np.sqrt(max(self.P[0, 0], self.P[1, 1])))
