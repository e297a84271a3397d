"""The simulated robots' own side: each drives by the `navigate` behaviour, toward its guidance or its patrol.

A robot with a route steers by the goal its RobotAgent keeps from the
cameras' guidance; a robot sent back to patrol after a call steers, with the
same behaviour, to the nearest then the next waypoint of its patrol path;
a robot never called follows its scripted patrol. Rangers are cast in the
building (a Pioneer-like front ring of eight).
"""

from __future__ import annotations

import math

from behaviours.navigate import Navigate, NavigateConfig
from core.types import BaseState, Pose2D, RangeReading
from fakes.building.world import BuildingWorld
from network.robot_agent import RobotAgent

SONAR_ANGLES = (-1.57, -0.9, -0.5, -0.2, 0.2, 0.5, 0.9, 1.57)  # rad


class Fleet:
    def __init__(self, world: BuildingWorld, robots: dict[str, RobotAgent]) -> None:
        self.world, self.robots = world, robots
        self.navigators = {n: Navigate(ra.goal, NavigateConfig()) for n, ra in robots.items()}
        self.patrol_wp: dict[str, int | None] = {n: 0 for n in robots}
        self.patrollers = {n: Navigate((lambda n_: lambda now: self._patrol_goal(n_))(n), NavigateConfig())
                           for n in robots}

    def _patrol_goal(self, name: str) -> float:
        body = self.world.robots[name]
        wps = body.spec.waypoints
        if self.patrol_wp[name] is None:
            self.patrol_wp[name] = min(range(len(wps)), key=lambda i: math.dist(wps[i], (body.x, body.y)))
        x, y = wps[self.patrol_wp[name]]
        if math.hypot(x - body.x, y - body.y) < 0.4:
            self.patrol_wp[name] = (self.patrol_wp[name] + 1) % len(wps)
            x, y = wps[self.patrol_wp[name]]
        return math.atan2(y - body.y, x - body.x)

    def drive(self) -> None:
        """One control tick for every robot on a route or back from one (before the world steps)."""
        w = self.world
        for name, ra in self.robots.items():
            body = w.robots[name]
            if not (ra.busy or body.driven):
                continue
            ranges = tuple(RangeReading(a, w.raycast(body.x, body.y, body.theta + a, 3.0), max_range=3.0)
                           for a in SONAR_ANGLES)
            st = BaseState(w.t, Pose2D(body.x, body.y, body.theta), ranges=ranges, pose_source="truth")
            if ra.busy:
                self.patrol_wp[name] = None
                cmd = self.navigators[name].step(None, st, w.t)
            else:
                cmd = self.patrollers[name].step(None, st, w.t)
            w.command(name, cmd.v, cmd.w)

    def odometry(self) -> None:
        for name, ra in self.robots.items():
            ra.odometry(self.world.t, self.world.robots[name].theta)
