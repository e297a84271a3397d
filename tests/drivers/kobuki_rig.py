"""Test helper: the real Kobuki driver against the fake firmware over a real pty, in lockstep on a SimClock."""

from __future__ import annotations

from core.clock import SimClock
from drivers.kobuki.config import KobukiConfig
from drivers.kobuki.driver import Kobuki
from drivers.pty_pair import PtyPair
from drivers.runner import lockstep
from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.kobuki.firmware import KobukiFakeOptions, make_fake
from fakes.runner import LockstepLink


class Rig:
    """Owns a SimClock, a world, the fake's LockstepLink and the driver; pump() is one simulated step."""

    def __init__(self, dt: float = 0.01, world=None, options: KobukiFakeOptions | None = None, **config) -> None:
        self.dt = dt
        self.clock = SimClock()
        self.world = world or EmptyWorld(DiffDriveBody(max_accel=2.0, max_angular_accel=8.0))
        self.fake = make_fake(self.world, options)
        self.pair = PtyPair()
        self.link = LockstepLink(self.fake, self.pair)
        self.port = self.pair.open_driver_port(115200, timeout=0)
        self.config = KobukiConfig(port=self.pair.slave_path, **config)
        self.driver = Kobuki(self.config, self.clock, port=self.port, runner=lockstep(self.pump))
        self.frozen = False  # True: the fake stops being serviced (device hung)

    def pump(self) -> None:
        now = self.clock.advance(self.dt)
        self.world.step(self.dt)
        if not self.frozen:
            self.pair.settle()  # the driver's last writes reach the fake before it reads
            self.link.poll(now)
        self.pair.settle()

    def step(self) -> float:
        self.pump()
        now = self.clock.now()
        self.driver.poll(now)
        return now

    def run(self, seconds: float, each=None) -> None:
        for _ in range(int(round(seconds / self.dt))):
            now = self.step()
            if each is not None and each(now):
                return

    def close(self) -> None:
        self.driver.close()
        self.pair.close()

    def __enter__(self) -> "Rig":
        self.driver.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
