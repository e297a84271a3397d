"""Pixel <-> direction: bearing and elevation (rad) from the intrinsics and the camera's pan/tilt at capture.

Conventions (vision/types.py, REP-103): bearing positive to the left of the
robot's forward axis, elevation positive up; pixel x right, y down. So a
pixel left of the principal point (u < cx) has positive bearing:
bearing = pan + atan((cx - u) / fx), elevation = tilt + atan((cy - v) / fy).
Adding pan/tilt to the in-image angle is the small-offset approximation of a
pan-then-tilt head (exact for pan alone at zero tilt); it is what a tracking
loop centring the target needs, and its error is below a pixel for the
tilts a follower uses.
"""

from __future__ import annotations

import logging
import math

from core.types import Intrinsics

log = logging.getLogger(__name__)


def bearing_elevation(u: float, v: float, cam: Intrinsics, pan: float = 0.0, tilt: float = 0.0) -> tuple[float, float]:
    """(bearing, elevation) in radians of pixel (u, v) seen by a camera at `pan`, `tilt` (rad)."""
    if cam.fx <= 0 or cam.fy <= 0:
        raise ValueError(f"camera intrinsics: fx={cam.fx}, fy={cam.fy}, expected focal lengths > 0 px")
    return pan + math.atan((cam.cx - u) / cam.fx), tilt + math.atan((cam.cy - v) / cam.fy)


def pixel_of(bearing: float, elevation: float, cam: Intrinsics, pan: float = 0.0,
             tilt: float = 0.0) -> tuple[float, float] | None:
    """Where a direction (rad) appears in the image at `pan`, `tilt`; None when it is behind the camera.

    The inverse of `bearing_elevation`: trackers use it to move a search
    window when the head has turned between frames.
    """
    db, de = bearing - pan, elevation - tilt
    if abs(db) >= math.pi / 2 or abs(de) >= math.pi / 2:
        return None
    return cam.cx - cam.fx * math.tan(db), cam.cy - cam.fy * math.tan(de)


def angular_size(size_px: float, focal_px: float) -> float:
    """Angle (rad) subtended by `size_px` pixels centred on the optical axis."""
    return 2.0 * math.atan(size_px / (2.0 * focal_px))
