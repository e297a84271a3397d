"""The `navigate` behaviour: drive toward a goal heading with potential fields, around what the rangers see.

Seed 004, section 5.3: the goal (the heading a camera commanded) attracts
the robot with a unit force; every ranger echo nearer than `influence`
repels it along the sensor's axis with a force growing as 1/d - 1/influence
(Khatib's potential fields). The robot turns toward the sum and drives at a
speed that falls as the turn grows and as the nearest obstacle ahead comes
closer; it stops dead within `stop_distance` of something ahead, and with no
goal it stands still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from typing import Callable, Literal

from behaviours.types import Behaviour, Command
from core.schema import spec
from core.types import BaseState, PanTiltState
from vision.types import Percept


@dataclass(frozen=True)
class NavigateConfig:
    """The potential-field gains; also the robot config's `behaviour` section with `type: navigate`."""

    type: Literal["navigate"] = "navigate"
    max_speed: float = spec(0.5, gt=0.0, le=3.0, unit="m/s", doc="top forward speed (the seed's Pioneer drove at 0.5 m/s)")
    max_turn: float = spec(1.2, gt=0.0, le=6.0, unit="rad/s", doc="turn rate cap")
    turn_gain: float = spec(1.5, gt=0.0, le=20.0, unit="1/s", doc="turn rate per rad between the heading and the field's resultant")
    influence: float = spec(1.0, gt=0.0, le=5.0, unit="m", doc="ranger echoes nearer than this repel")
    repulsion: float = spec(0.6, ge=0.0, le=10.0, doc="strength of the repulsion (Khatib's potential, 1/d - 1/influence)")
    stop_distance: float = spec(0.3, ge=0.0, le=3.0, unit="m", doc="stop (turning only) when an echo ahead is this near")
    ahead: float = spec(0.6, gt=0.0, le=3.2, unit="rad", doc="a ranger within this of forward looks ahead")


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


class Navigate(Behaviour):
    """Pure logic: the goal heading (odometry frame, from `goal(now)`, e.g. a RobotAgent) and base state in, command out."""

    def __init__(self, goal: Callable[[float], float | None], cfg: NavigateConfig | None = None) -> None:
        self.cfg = cfg or NavigateConfig()
        self.goal = goal
        self._state = "idle"
        self._turn = 0.0

    @property
    def state_name(self) -> str:
        return self._state

    def step(self, percept: Percept | None, state: BaseState, now: float,
             head: PanTiltState | None = None) -> Command:
        cfg = self.cfg
        goal_heading = self.goal(now)
        if goal_heading is None:
            self._state = "idle"
            return Command(0.0, 0.0, reason="no guidance")
        err = wrap(goal_heading - state.pose.theta)
        fx, fy = math.cos(err), math.sin(err)  # attraction, robot frame
        nearest_ahead = math.inf
        for r in state.ranges:
            d = r.distance
            if d is None or not math.isfinite(d) or d <= 0:
                continue
            if abs(wrap(r.angle)) <= cfg.ahead:
                nearest_ahead = min(nearest_ahead, d)
            if d < cfg.influence:
                k = cfg.repulsion * (1.0 / d - 1.0 / cfg.influence) / (d * d)
                fx -= k * math.cos(r.angle)
                fy -= k * math.sin(r.angle)
        steer = math.atan2(fy, fx)
        # Facing away from the resultant, its side flips with every small turn: keep turning one way.
        if abs(steer) > 2.0 and self._turn != 0.0:
            steer = math.copysign(abs(steer), self._turn)
        self._turn = math.copysign(1.0, steer) if steer != 0.0 else 0.0
        w = max(-cfg.max_turn, min(cfg.max_turn, cfg.turn_gain * steer))
        if nearest_ahead <= cfg.stop_distance:
            self._state = "blocked"
            return Command(0.0, w, reason="obstacle ahead")
        slow = min(1.0, (nearest_ahead - cfg.stop_distance) / cfg.influence) if math.isfinite(nearest_ahead) else 1.0
        v = cfg.max_speed * max(0.0, math.cos(steer)) * slow
        self._state = "navigating"
        return Command(v, w, reason="potential field")
