"""A robot's side of the network (sans-I/O): answers calls, takes a route, turns guidance into a goal heading.

Free robots accept a call and busy ones decline (seed 004, section 5.2).
When the caller announces a route for this robot, the robot takes it and
tells the cameras which route it follows. Guidance counts only from a camera
on its route at or past the leg it is on, so control hands over from camera
to camera and never goes back; the bearing is relative to the robot's
heading when the camera's frame was taken, so the goal heading is kept in
the robot's own odometry frame from the heading it had then.
"""

from __future__ import annotations

import bisect
import math

from network.messages import Answer, Call, Guidance, Route


class RobotAgent:
    def __init__(self, name: str, guidance_timeout: float = 3.0) -> None:
        self.name = name
        self.route: Route | None = None
        self.leg = 0
        self.goal_heading: float | None = None  # odometry frame, rad
        self.goal_time = -math.inf
        self.arrived_calls: list[str] = []
        self.guidance_timeout = guidance_timeout
        self._headings: list[tuple[float, float]] = []

    @property
    def busy(self) -> bool:
        return self.route is not None

    def odometry(self, t: float, theta: float) -> None:
        """The base's heading now (kept for a few seconds, to read it back at a frame's time)."""
        self._headings.append((t, theta))
        if len(self._headings) > 200:
            del self._headings[:100]

    def heading_at(self, t: float) -> float | None:
        """The heading at time t; the newest one when t is not within the kept history.

        A camera on another computer stamps its frames with its own clock; a
        time outside what the robot remembers (by more than a second) says the
        clocks disagree, and the heading when the guidance arrived is the best
        guess (off by the turn during the message's delay)."""
        if not self._headings:
            return None
        if not self._headings[0][0] - 1.0 <= t <= self._headings[-1][0] + 1.0:
            return self._headings[-1][1]
        i = bisect.bisect_left(self._headings, (t, -math.inf))
        i = min(max(i, 0), len(self._headings) - 1)
        return self._headings[i][1]

    def goal(self, t: float) -> float | None:
        """The heading to drive toward (odometry frame), or None with no fresh guidance."""
        if self.route is None or t - self.goal_time > self.guidance_timeout:
            return None
        return self.goal_heading

    def on_message(self, msg, t: float) -> list:
        if isinstance(msg, Call):
            return [Answer(self.name, t, msg.call_id, self.name, accept=not self.busy)]
        if isinstance(msg, Route) and msg.robot == self.name and msg.sender != self.name:
            if self.busy or msg.sender != msg.path[-1]:
                return []
            self.route, self.leg, self.goal_heading = msg, 0, None
            return [Route(self.name, t, msg.call_id, self.name, msg.path, msg.u, msg.v)]
        if isinstance(msg, Guidance) and msg.robot == self.name and self.route is not None:
            if msg.call_id != self.route.call_id:
                return []
            if msg.sender in self.route.path:
                leg = self.route.path.index(msg.sender)
            elif msg.leg == -1 and self.leg == 0 and t - self.goal_time > 1.0:
                leg = 0  # a neighbour of the first camera leads it back there, while that camera is silent
            else:
                return []
            if leg < self.leg:
                return []
            self.leg = leg
            if msg.arrived and leg == len(self.route.path) - 1:
                self.arrived_calls.append(self.route.call_id)
                self.route, self.goal_heading = None, None
                return []
            base = self.heading_at(msg.t)
            if base is not None:
                self.goal_heading = base + msg.bearing
                self.goal_time = t
        return []
