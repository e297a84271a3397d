"""Value types that cross layer boundaries. SI units everywhere: m, m/s, rad, rad/s, s, V.

Angles follow REP-103: x forward, y left, theta counter-clockwise from x;
positive pan turns the camera left, positive tilt looks up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np


@dataclass(frozen=True)
class Pose2D:
    """A pose on the floor plane: metres and radians (theta wrapped to (-pi, pi])."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def distance_to(self, other: "Pose2D") -> float:
        return math.hypot(other.x - self.x, other.y - self.y)


@dataclass(frozen=True)
class RangeReading:
    """One sonar / ultrasonic / IR range, with where the sensor sits on the body.

    `angle` is the sensor's pointing direction relative to the robot's forward
    axis; (x, y) its position in the robot frame. `distance` is None when the
    sensor saw no echo within `max_range`.
    """

    angle: float
    distance: float | None
    x: float = 0.0
    y: float = 0.0
    max_range: float = 5.0
    fov: float = math.radians(30.0)


@dataclass(frozen=True)
class BaseState:
    """Everything a mobile base reports, as of `timestamp` (seconds on the shared clock).

    Tuples of bools are ordered as the platform documents them (left to right
    for Kobuki's three bumpers; front ring then rear ring for Pioneer's).
    `pose_source` says how far to trust `pose`: "odometry" (wheel encoders),
    "dead-reckoning" (integrated commands, no feedback), "board" (the
    controller's own estimate) or "truth" (simulation ground truth).
    """

    timestamp: float
    pose: Pose2D = Pose2D()
    v: float = 0.0
    w: float = 0.0
    bumpers: tuple[bool, ...] = ()
    cliffs: tuple[bool, ...] = ()
    wheel_drops: tuple[bool, ...] = ()
    ranges: tuple[RangeReading, ...] = ()
    battery_voltage: float | None = None
    battery_fraction: float | None = None
    motors_enabled: bool = True
    stalled: tuple[bool, ...] = ()
    pose_source: str = "odometry"
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def bumped(self) -> bool:
        return any(self.bumpers)

    @property
    def cliff(self) -> bool:
        return any(self.cliffs)

    @property
    def wheel_dropped(self) -> bool:
        return any(self.wheel_drops)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels for an image of `width` x `height`."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov: float, vfov: float | None = None) -> "Intrinsics":
        """From the horizontal field of view (radians); square pixels unless `vfov` is given."""
        fx = (width / 2.0) / math.tan(hfov / 2.0)
        fy = fx if vfov is None else (height / 2.0) / math.tan(vfov / 2.0)
        return cls(width, height, fx, fy, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def hfov(self) -> float:
        return 2.0 * math.atan((self.width / 2.0) / self.fx)

    def scaled(self, width: int, height: int) -> "Intrinsics":
        sx, sy = width / self.width, height / self.height
        return Intrinsics(width, height, self.fx * sx, self.fy * sy,
                          (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5)


@dataclass(frozen=True, eq=False)
class Frame:
    """One camera image (BGR uint8, H x W x 3) stamped at capture on the shared clock.

    `pan`/`tilt` are the camera head's angles at capture (0 for a fixed
    camera) and `camera_moving` whether the head was moving then, so vision
    can correct or discard. `depth`, where the platform has one, is metres
    (float32, H x W, aligned to `image`; 0 or NaN where unknown).
    """

    image: np.ndarray
    timestamp: float
    seq: int
    intrinsics: Intrinsics
    pan: float = 0.0
    tilt: float = 0.0
    camera_moving: bool = False
    depth: np.ndarray | None = None
    truth: Any = None  # ground truth from the simulated world, None on real hardware

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    @property
    def height(self) -> int:
        return int(self.image.shape[0])


@dataclass(frozen=True)
class DeviceInfo:
    """Who a device says it is, for `robot check` and logs."""

    kind: str
    model: str = ""
    firmware: str = ""
    serial: str = ""
    port: str = ""
    details: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DriveLimits:
    """What a base can be asked to do: speeds (m/s, rad/s) and accelerations (m/s^2, rad/s^2)."""

    max_v: float
    max_w: float
    max_accel: float = 0.5
    max_angular_accel: float = 2.0
    wheel_base: float = 0.3


@dataclass(frozen=True)
class PanTiltLimits:
    """Mechanical range (rad) and top speeds (rad/s) of a camera head."""

    pan_min: float
    pan_max: float
    tilt_min: float
    tilt_max: float
    max_pan_rate: float
    max_tilt_rate: float
    zoom_min: float = 0.0
    zoom_max: float = 0.0


@dataclass(frozen=True)
class PanTiltState:
    """Where the head is (rad), whether it is moving, zoom as a fraction 0..1, as of `timestamp`."""

    timestamp: float
    pan: float = 0.0
    tilt: float = 0.0
    moving: bool = False
    zoom: float = 0.0
