"""A robot on a seed 004 camera network: `behaviour: {type: navigate}` with its goal from the cameras over Zenoh.

`robot run CONFIG` with `behaviour.type: navigate` builds the robot as
always (any base, real or its byte-level fake, through the same loop and
its safety checks) and adds two parts:

- `NetworkLink`, opened and closed with the devices: a Zenoh session on the
  network named by `network.config` (its name, signing key and zenoh
  section, as the camera agents use them). Messages heard are decoded and
  checked in Zenoh's thread and queued; the tick takes them without
  waiting, and what the robot says back (its answer to a call, the route
  it takes) is published by a loop observer after the tick, so the
  behaviour itself does no I/O.
- `NetworkNavigate`, the behaviour: a `RobotAgent` (answers calls, takes a
  route, keeps the goal heading from guidance in the odometry frame) and
  the `Navigate` potential-field behaviour (goal attraction, repulsion
  from the base's rangers). Its pose is the base's own odometry: guidance
  is a bearing relative to the heading the robot had when the camera took
  its frame, so no shared map or world frame is needed.

Stale guidance is a stop: with no guidance for `network.guidance_timeout`
seconds (a camera died, the network broke, the robot arrived) the command
is stop, said once in the log; a stale camera or base stops the robot as in
any run (robot/loop.py).
"""

from __future__ import annotations

import logging
import math
import queue
from pathlib import Path
from typing import Any

from behaviours.navigate import Navigate
from behaviours.types import STOP, Behaviour, Command
from core.errors import ConfigError
from core.paths import resolve_beside
from core.types import BaseState, PanTiltState
from network.robot_agent import RobotAgent
from vision.types import Percept

log = logging.getLogger(__name__)


class NetworkLink:
    """This robot's Zenoh session on the camera network: messages heard go to `inbox`, `outbox` is sent after a tick."""

    def __init__(self, robot_config: Any) -> None:
        from fakes.building.spec import load_building
        from network.config import load_network_config, read_key

        n = robot_config.network
        path = resolve_beside(n.config, "network.config", robot_config.source or None)
        self.net = load_network_config(path)
        spec = load_building(self.net.world)
        robots = [r.name for r in spec.robots]
        if n.robot not in robots:
            raise ConfigError(f"network.robot: {n.robot!r} is not a robot of the network's world file "
                              f"{self.net.world} (its robots: {robots})", robot_config.source or None)
        self.cameras = [c.name for c in self.net.cameras] if self.net.cameras else [c.name for c in spec.cameras]
        self.key = read_key(self.net, Path.cwd())
        self.robot = n.robot
        self.name = f"network ({self.net.name}, robot {n.robot})"
        self.outbox: list = []
        self.sent = 0
        self._bus = None

    @property
    def inbox(self) -> queue.Queue:
        if self._bus is None:
            raise RuntimeError(f"{self.name}: used before open()")
        return self._bus.inbox

    @property
    def rejected(self) -> int:
        return self._bus.rejected if self._bus is not None else 0

    def open(self) -> None:
        if self._bus is not None:
            return
        from network.zenoh_bus import ZenohBus
        # index None: a robot listens on a free port and dials every camera agent (network/zenoh_bus.py)
        self._bus = ZenohBus(self.net, self.robot, None, len(self.cameras), self.key, Path.cwd())
        log.info("%s: joined, dialling %d camera agent(s)", self.name, len(self.cameras))

    def flush(self, _record: Any = None) -> None:
        """A loop observer: send what the robot said during the tick."""
        out, self.outbox = self.outbox, []
        for msg in out:
            self._bus.publish(msg)
            self.sent += 1

    def close(self) -> None:
        if self._bus is not None:
            bus, self._bus = self._bus, None
            bus.close()


class NetworkNavigate(Behaviour):
    """The `navigate` behaviour steered by the camera network's guidance (see the module docstring)."""

    def __init__(self, cfg: Any, link: NetworkLink) -> None:
        self.link = link
        self.agent = RobotAgent(link.robot, cfg.network.guidance_timeout)
        self.nav = Navigate(self.agent.goal, cfg.behaviour)
        self.heard = 0
        self.guided = False  # had fresh guidance at the last tick
        self._state = "waiting"

    @property
    def state_name(self) -> str:
        return self._state

    def step(self, percept: Percept | None, state: BaseState, now: float,
             head: PanTiltState | None = None) -> Command:
        stamp = state.timestamp if math.isfinite(state.timestamp) else now
        self.agent.odometry(stamp, state.pose.theta)
        while True:
            try:
                msg = self.link.inbox.get_nowait()
            except queue.Empty:
                break
            self.heard += 1
            self.link.outbox.extend(self.agent.on_message(msg, now))
        fresh = self.agent.goal(now) is not None
        if self.guided and not fresh:
            if self.agent.route is None:
                log.info("%s: route ended (arrived at %s): standing still", self.link.name,
                         self.agent.arrived_calls[-1] if self.agent.arrived_calls else "?")
            else:
                log.warning("%s: no guidance for %.1f s: stopped", self.link.name, self.agent.guidance_timeout)
        self.guided = fresh
        if not fresh:
            self._state = "routed" if self.agent.route is not None else "waiting"
            return STOP
        cmd = self.nav.step(percept, state, now, head)
        self._state = self.nav.state_name
        return cmd

    def summary(self) -> dict[str, Any]:
        return {"robot": self.link.robot, "network": self.link.net.name, "heard": self.heard,
                "sent": self.link.sent, "rejected": self.link.rejected,
                "route": list(self.agent.route.path) if self.agent.route is not None else None,
                "arrived": list(self.agent.arrived_calls)}
