"""Test rig: the real VISCA driver against the fake camera over a real pseudo-terminal, in lockstep.

One SimClock drives everything; `pump()` is what the driver calls while it
waits (handshake), `run(seconds)` is what the simulation runner does.
"""

from __future__ import annotations

from typing import Callable

from core.clock import SimClock
from drivers.pty_pair import PtyPair
from drivers.visca.config import ViscaConfig
from drivers.visca.driver import ViscaPanTilt
from fakes.kinematics import EmptyWorld
from fakes.runner import LockstepLink
from fakes.visca.camera import FakeOptions
from fakes.visca.firmware import make_fake


class Rig:
    def __init__(self, model: str = "EVI-D100", dt: float = 0.005, options: FakeOptions | None = None,
                 **config) -> None:
        self.dt = dt
        self.clock = SimClock()
        self.world = EmptyWorld()
        self.pair = PtyPair()
        self.core = make_fake(self.world, options or FakeOptions(model=model))
        self.camera = self.core.camera
        self.link = LockstepLink(self.core, self.pair)
        port = self.pair.open_driver_port(baudrate=9600, timeout=0.05)
        self.config = ViscaConfig(port=self.pair.slave_path, model=model, **config)
        self.cam = ViscaPanTilt(self.config, self.clock, port=port, pump=self.pump)

    def pump(self) -> None:
        self.pair.settle()
        now = self.clock.advance(self.dt)
        self.world.step(self.dt)
        self.link.poll(now)
        self.pair.settle()

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.dt))):
            self.pump()
            self.cam.poll(self.clock.now())

    def run_until(self, pred: Callable[[], bool], timeout: float) -> bool:
        end = self.clock.now() + timeout
        while self.clock.now() < end:
            self.pump()
            self.cam.poll(self.clock.now())
            if pred():
                return True
        return pred()

    def names(self) -> list[str]:
        return [r.name for r in self.camera.received]

    def close(self) -> None:
        self.cam.close()
        self.pair.settle()
        self.link.poll(self.clock.now())
        self.pair.close()
