"""Stage 4 of seed 004: a sighting's pixel position onto the floor, from the camera's calibration.

The marker's height above the floor is known, so the pixel's viewing ray
meets the marker plane at one point; that point is the robot's position.
The heading is the image heading carried onto the floor the same way (one
strip length ahead of the centre).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Calibration:
    """Pinhole intrinsics and the world-to-camera rotation R and translation t (x_cam = R x_world + t)."""

    fx: float
    fy: float
    cx: float
    cy: float
    R: tuple[tuple[float, float, float], ...]
    t: tuple[float, float, float]

    def ray(self, u: float, v: float) -> tuple[np.ndarray, np.ndarray]:
        """Camera centre and viewing direction (world frame) through pixel (u, v)."""
        R = np.asarray(self.R, float)
        t = np.asarray(self.t, float)
        centre = -R.T @ t
        d = R.T @ np.array([(u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0])
        return centre, d


def floor_point(cal: Calibration, u: float, v: float, height: float) -> tuple[float, float] | None:
    """Where the ray through (u, v) meets the plane z = height; None above the horizon."""
    c, d = cal.ray(u, v)
    if abs(d[2]) < 1e-9:
        return None
    s = (height - c[2]) / d[2]
    if s <= 0:
        return None
    p = c + s * d
    return float(p[0]), float(p[1])


def floor_pose(cal: Calibration, u: float, v: float, heading: float, height: float,
               step_px: float = 10.0) -> tuple[float, float, float] | None:
    """(x, y, theta) on the floor of a sighting at (u, v) heading `heading` in the image."""
    p = floor_point(cal, u, v, height)
    q = floor_point(cal, u + step_px * math.cos(heading), v + step_px * math.sin(heading), height)
    if p is None or q is None:
        return None
    return p[0], p[1], math.atan2(q[1] - p[1], q[0] - p[0])
