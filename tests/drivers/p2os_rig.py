"""Test rig: the real P2OS driver against the fake firmware over a real pty, in lockstep on a SimClock."""

from __future__ import annotations

import dataclasses
from typing import Callable

from core.clock import SimClock
from drivers.p2os.config import P2OSConfig
from drivers.p2os.driver import P2OS
from drivers.pty_pair import PtyPair
from drivers.runner import lockstep
from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.p2os.firmware import FakeP2OSConfig, make_fake
from fakes.runner import LockstepLink


def p3dx_world() -> EmptyWorld:
    # track 357 mm = 2 / DiffConvFactor 0.0056 (sheet section 6)
    return EmptyWorld(DiffDriveBody(wheel_base=0.357, max_accel=2.0, max_angular_accel=8.0))


class Rig:
    """Owns the clock, world, fake, pty and driver; `pump()` is one simulated step."""

    def __init__(self, config: P2OSConfig | None = None, fake: FakeP2OSConfig | None = None,
                 world: EmptyWorld | None = None, dt: float = 0.01, uart: bool = True, **overrides) -> None:
        config = config or P2OSConfig(port="unused")
        self.config = dataclasses.replace(config, **overrides) if overrides else config
        self.clock = SimClock()
        self.dt = dt
        self.world = world or p3dx_world()
        self.core = make_fake(self.world, fake)
        self.pair = PtyPair()
        self.link = LockstepLink(self.core, self.pair)
        self.port = self.pair.open_driver_port(baudrate=self.config.baud, timeout=0.05)
        self.uart = uart  # emulate a UART: bytes at the wrong baud are garbage
        self.driver = P2OS(self.config, self.clock, port=self.port, runner=lockstep(self.pump))
        self.steps = 0

    def pump(self) -> None:
        now = self.clock.advance(self.dt)
        self.world.step(self.dt)
        self.pair.settle()
        if self.uart and not self.port.closed:
            self.core.line_baud = self.port.baudrate
        self.link.poll(now)
        self.pair.settle()
        self.steps += 1

    def run(self, seconds: float, each: Callable[[], None] | None = None, poll: bool = True) -> None:
        for _ in range(int(round(seconds / self.dt))):
            self.pump()
            if each is not None:
                each()
            if poll:
                self.driver.poll(self.clock.now())

    def close(self) -> None:
        self.driver.close()
        self.port.close()
        self.pair.close()

    def __enter__(self) -> "Rig":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
