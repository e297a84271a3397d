"""Test rig: the real MAVLink PWM driver against the fake board over a real pseudo-terminal, in lockstep."""

from __future__ import annotations

import dataclasses

from core.clock import SimClock
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.driver import MavlinkPwmBase
from drivers.pty_pair import PtyPair
from drivers.runner import lockstep
from fakes.kinematics import EmptyWorld
from fakes.mavlink_pwm.firmware import FakeBoardConfig, make_fake
from fakes.runner import LockstepLink


class Rig:
    """Owns a SimClock, a world, the fake board on a pty's device end and the driver on its slave end."""

    def __init__(self, config: MavlinkPwmConfig | None = None, board: FakeBoardConfig | None = None,
                 world=None, dt: float = 0.01, **overrides) -> None:
        cfg = config or MavlinkPwmConfig(port="(pty)")
        if overrides:
            cfg = dataclasses.replace(cfg, **overrides)
        self.config = cfg
        self.clock = SimClock()
        self.world = world or EmptyWorld()
        self.world.body.wheel_base = cfg.wheel_base  # the robot the config describes
        self.dt = dt
        self.pair = PtyPair()
        self.core = make_fake(self.world, board or FakeBoardConfig())
        self.link = LockstepLink(self.core, self.pair)
        self.port = self.pair.open_driver_port(baudrate=cfg.baud, timeout=0.05)
        self.driver = MavlinkPwmBase(cfg, self.clock, port=self.port, runner=lockstep(self.pump))
        self.silent = False  # when True the board's bytes are thrown away (a board that went quiet)

    def pump(self) -> None:
        now = self.clock.advance(self.dt)
        self.world.step(self.dt)
        if self.silent:
            self.core.feed(self.pair.read(), now)
            self.core.poll(now)
        else:
            self.link.poll(now)
        self.pair.settle()

    def run(self, seconds: float) -> None:
        end = self.clock.now() + seconds
        while self.clock.now() < end - 1e-9:
            self.pump()
            self.driver.poll(self.clock.now())

    def close(self) -> None:
        self.driver.close()
        self.pair.close()
