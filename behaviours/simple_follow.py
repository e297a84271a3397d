"""A first, deliberately small follow behaviour: turn to centre the target, drive to hold the distance.

It is the seam the full state machine (search, centre, follow,
wait-on-obstacle, re-acquire) replaces; it already stops for bumpers, cliffs,
wheel drops and short range readings ahead, because nothing that moves a
motor may skip that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from behaviours.types import Behaviour, Command
from drivers.schema import spec
from drivers.types import BaseState, PanTiltState
from vision.types import Percept


@dataclass
class SimpleFollowConfig:
    """Gains and limits of the small follower (SI units)."""

    type: Literal["simple-follow"] = "simple-follow"
    distance: float = spec(1.0, gt=0.1, le=10.0, unit="m", doc="distance to hold from the target (seed 002: 1 m)")
    max_v: float = spec(0.3, gt=0.0, le=2.0, unit="m/s", doc="forward speed cap")
    max_w: float = spec(1.2, gt=0.0, le=6.0, unit="rad/s", doc="turn rate cap")
    k_turn: float = spec(1.6, gt=0.0, le=20.0, unit="1/s", doc="turn rate per radian of bearing")
    k_distance: float = spec(0.8, gt=0.0, le=10.0, unit="1/s", doc="forward speed per metre of distance error")
    centre_tolerance_deg: float = spec(8.0, gt=0.0, le=90.0, unit="deg", doc="bearing within which the robot drives")
    search_rate: float = spec(0.62, ge=0.0, le=3.0, unit="rad/s", doc="rotation while searching (seed 001: 0.62)")
    lost_hold: float = spec(1.0, ge=0.0, le=30.0, unit="s", doc="keep turning toward the last bearing this long before searching")
    stop_distance: float = spec(0.35, ge=0.0, le=5.0, unit="m", doc="stop when a range reading ahead is shorter")


SIMPLE_STATES = ["search", "centre", "follow", "wait", "reacquire"]


class SimpleFollow(Behaviour):
    """Proportional bearing and distance control with an obstacle stop and a rotating search."""

    def __init__(self, config: SimpleFollowConfig) -> None:
        self.cfg = config
        self._state = "search"
        self._last_seen = -math.inf
        self._last_bearing = 0.0

    @property
    def state_name(self) -> str:
        return self._state

    def _blocked(self, state: BaseState) -> str | None:
        if state.bumped:
            return "bumper"
        if state.cliff:
            return "cliff"
        if state.wheel_dropped:
            return "wheel drop"
        if any(state.stalled):  # pushing something no sensor saw (a Pioneer without a bumper ring)
            return "motor stall"
        for r in state.ranges:
            if r.distance is not None and abs(r.angle) < math.radians(30) and r.distance < self.cfg.stop_distance:
                return f"range {r.distance:.2f} m ahead"
        return None

    def step(self, percept: Percept | None, state: BaseState, now: float,
             head: PanTiltState | None = None) -> Command:
        c = self.cfg
        target = percept.followed if percept is not None else None
        if target is not None:
            self._last_seen = now
            self._last_bearing = target.bearing
        why = self._blocked(state)
        if why is not None:
            self._state = "wait"
            return Command(0.0, 0.0, reason=f"obstacle: {why}")
        if target is None:
            if now - self._last_seen <= c.lost_hold:
                self._state = "reacquire"
                w = math.copysign(min(c.max_w, c.search_rate), self._last_bearing or 1.0)
                return Command(0.0, w, reason="target lost: turning toward last bearing")
            self._state = "search"
            return Command(0.0, math.copysign(c.search_rate, self._last_bearing or 1.0), reason="searching")
        w = max(-c.max_w, min(c.max_w, c.k_turn * target.bearing))
        if abs(target.bearing) > math.radians(c.centre_tolerance_deg) or target.distance is None:
            self._state = "centre"
            return Command(0.0, w, reason="centring")
        self._state = "follow"
        err = target.distance - c.distance
        v = max(-c.max_v, min(c.max_v, c.k_distance * err))
        v *= max(0.0, math.cos(target.bearing))
        return Command(v, w, reason="following")
