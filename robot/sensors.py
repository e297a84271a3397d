"""Which obstacle sensors a config declares, and which of them an opened base has not reported.

A base whose rangers are its only obstacle stop (configs/pwm.yaml: three
ultrasonic rangers over MAVLink) must not be trusted when the board sends no
readings: `robot check` names each silent sensor and fails, and `robot drive`
refuses to move (unless told --no-sensors).
"""

from __future__ import annotations

import math
from typing import Any

from core.types import BaseState

_TOL = 1e-3  # m / rad: a reading matches a declared mount at the same place and angle


def declared_sensors(base_cfg: Any) -> list[tuple[str, Any]]:
    """(name, mount or None) of each obstacle sensor the base section declares.

    A `ranges:` list declares one ranger per entry; P2OS's `sonar: true`
    declares the model's sonar ring (its discs come from the robot, so any one
    reporting counts).
    """
    out: list[tuple[str, Any]] = []
    for i, m in enumerate(getattr(base_cfg, "ranges", None) or []):
        ident = getattr(m, "id", None)
        angle = getattr(m, "angle_deg", None)
        name = f"ranger id {ident}" if ident is not None else f"ranger {i}"
        if angle is not None:
            name += f" at {angle:+g} deg"
        out.append((f"base.ranges[{i}] ({name})", m))
    if getattr(base_cfg, "type", "") == "p2os" and getattr(base_cfg, "sonar", False):
        out.append(("base.sonar (the sonar ring)", None))
    return out


def _matches(mount: Any, reading: Any) -> bool:
    if abs(reading.x - mount.x) > _TOL or abs(reading.y - mount.y) > _TOL:
        return False
    angle = getattr(mount, "angle_deg", None)
    return angle is None or abs(math.remainder(reading.angle - math.radians(angle), math.tau)) < _TOL


def silent_sensors(base_cfg: Any, state: BaseState) -> list[str]:
    """The declared sensors with no reading in `state` (a fresh state of the opened base)."""
    missing = []
    readings = list(state.ranges)
    for name, mount in declared_sensors(base_cfg):
        if mount is None:
            if not readings:
                missing.append(name)
            continue
        hit = next((r for r in readings if _matches(mount, r)), None)
        if hit is None:
            missing.append(name)
        else:
            readings.remove(hit)
    return missing
