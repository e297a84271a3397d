"""One harness per `DriveBase` / `PanTilt` implementation, so a single contract suite runs against all of them.

A harness owns the device under test and the far side it talks to: the
simulated world for the sim devices, or the byte-level fake firmware on a
real pseudo-terminal (the rigs of tests/drivers) for the real drivers. What
the contract asserts is measured on that FAR side (the fake's wheel set-point
or the world's body, the fake head's axes), never through the driver.

`step(seconds)` is what the robot's runner does meanwhile: the world and the
fakes advance and the device's I/O is serviced. An exception out of that
servicing belongs to the device's reader (its thread on a robot), not to the
caller, so it is recorded in `io_errors` and the contract asks the device to
raise it from its next call.
"""

from __future__ import annotations

import inspect
import math
import sys
from pathlib import Path
from typing import Any, Callable

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "drivers"))  # the rigs

from core.clock import SimClock  # noqa: E402
from core.types import DriveLimits, PanTiltLimits  # noqa: E402
from fakes.kinematics import DiffDriveBody, EmptyWorld  # noqa: E402

TICK = 0.05  # s: one control tick at the shipped 20 Hz loop rate
BASE_TIMEOUT = 0.5  # s: loop.base_timeout's default (robot/config.py)


class FaultyPort:
    """A real transport port with a fault switch: once `fault` is set, reads raise it.

    Stands for whatever can kill a reader that is not a dead port (a parser or
    bookkeeping bug on some input, a MemoryError): the bytes still flow through
    the real pty until the switch is thrown.
    """

    def __init__(self, port: Any) -> None:
        object.__setattr__(self, "_port", port)
        object.__setattr__(self, "fault", None)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "fault":
            object.__setattr__(self, name, value)
        else:
            setattr(self._port, name, value)

    def _trip(self) -> None:
        if self.fault is not None:
            raise self.fault

    def read(self, n: int = 4096) -> bytes:
        self._trip()
        return self._port.read(n)

    def read_available(self) -> bytes:
        self._trip()
        return self._port.read_available()


def build_driver(cls: type, config: Any, clock: SimClock, port: Any, pump: Callable[[], None], name: str) -> Any:
    """The driver on a lockstep runner stepping `pump` (session drivers), or in its own lockstep mode."""
    if "runner" in inspect.signature(cls).parameters:
        from drivers.runner import lockstep
        return cls(config, clock, port=port, runner=lockstep(pump), name=name)
    return cls(config, clock, port=port, pump=pump, name=name)


class FaultWorld(EmptyWorld):
    """An empty world whose scripted faults (as `fakes.world.World.active_faults`) a test can switch on."""

    def __init__(self, body: DiffDriveBody | None = None) -> None:
        super().__init__(body)
        self.faults: set[tuple[str, str]] = set()

    def active_faults(self, now: float | None = None) -> set[tuple[str, str]]:
        return set(self.faults)


class Harness:
    """What every harness offers; `dev` is the device under test."""

    name = "?"
    dev: Any
    has_reader = True  # False: no I/O of its own that could fail (the sim devices)

    def __init__(self) -> None:
        self.io_errors: list[BaseException] = []

    def open(self) -> "Harness":
        self.dev.open()
        return self

    def step(self, seconds: float = TICK) -> None:
        raise NotImplementedError

    def now(self) -> float:
        clock = getattr(self, "clock", None)
        return (clock or self.rig.clock).now()

    def starve(self, seconds: float = TICK) -> None:
        """The far side runs on; the device's reader gets no CPU (its I/O is not serviced)."""
        for _ in range(max(1, int(round(seconds / self.dt)))):
            self._far_side()

    def _far_side(self) -> None:
        self.rig.pump()

    def break_reader(self) -> None:
        """Make the device's reader fail with something that is not a dead port."""
        self.port.fault = RuntimeError("injected reader fault")

    def pull_cable(self) -> None:
        """The device end goes away (USB adapter pulled): the driver's port reads and writes fail."""
        self.link.hang_up()

    def cut_cable(self) -> None:
        """The serial line is cut but the port stays (RS-232 cable pulled): silence, both ways."""
        self.link.cut = True

    def close(self) -> None:
        try:
            self.dev.close()
        finally:
            self.release()

    def release(self) -> None:
        pass


def _serviced(h: Harness, pump: Callable[[], None], poll: Callable[[float], None], clock: SimClock,
              dt: float, seconds: float) -> None:
    for _ in range(max(1, int(round(seconds / dt)))):
        pump()
        if h.dev.closed:
            continue
        try:
            poll(clock.now())
        except Exception as exc:  # the reader's failure: the device must raise it from its next call
            h.io_errors.append(exc)


# ---- DriveBase ---------------------------------------------------------------------------------
class DriveHarness(Harness):
    @property
    def limits(self) -> DriveLimits:
        return self.dev.limits

    def wheels(self) -> tuple[float, float]:
        """(v m/s, w rad/s) the far side is driving the wheels toward now."""
        raise NotImplementedError


class SimBaseHarness(DriveHarness):
    name = "sim"
    has_reader = False

    def __init__(self) -> None:
        super().__init__()
        from fakes.sim_devices import SimBase
        self.clock = SimClock()
        self.world = FaultWorld(DiffDriveBody(max_v=1.5, max_w=4.0))
        self.dt = 0.01
        self.dev = SimBase(self.world, self.clock, DriveLimits(max_v=0.6, max_w=2.0, max_accel=2.0,
                                                                max_angular_accel=8.0), name="sim-base")

    def _far_side(self) -> None:
        self.world.step(self.dt)
        self.clock.advance(self.dt)

    def step(self, seconds: float = TICK) -> None:
        _serviced(self, self._far_side, self.dev.poll, self.clock, self.dt, seconds)

    def wheels(self) -> tuple[float, float]:
        return self.world.body.cmd_v, self.world.body.cmd_w

    def pull_cable(self) -> None:
        self.world.faults.add(("base", "error"))

    def cut_cable(self) -> None:
        self.world.faults.add(("base", "freeze"))


class P2OSHarness(DriveHarness):
    name = "p2os"

    def __init__(self) -> None:
        super().__init__()
        from drivers.p2os.driver import P2OS
        from p2os_rig import Rig
        self.rig = rig = Rig()
        self.port = rig.port = FaultyPort(rig.port)
        self.link = rig.link
        self.dt = rig.dt
        rig.driver = self.dev = build_driver(P2OS, rig.config, rig.clock, rig.port, rig.pump, "p2os-under-test")

    def step(self, seconds: float = TICK) -> None:
        r = self.rig
        _serviced(self, r.pump, self.dev.poll, r.clock, r.dt, seconds)

    def wheels(self) -> tuple[float, float]:
        return self.rig.core.commanded_wheels(self.rig.clock.now())

    def release(self) -> None:
        self.rig.port.close()
        self.rig.pair.close()


class KobukiHarness(DriveHarness):
    name = "kobuki"

    def __init__(self) -> None:
        super().__init__()
        from drivers.kobuki.driver import KobukiBase
        from kobuki_rig import Rig
        self.rig = rig = Rig()
        self.port = rig.port = FaultyPort(rig.port)
        self.link = rig.link
        self.dt = rig.dt
        rig.driver = self.dev = build_driver(KobukiBase, rig.config, rig.clock, rig.port, rig.pump,
                                             "kobuki-under-test")

    def step(self, seconds: float = TICK) -> None:
        r = self.rig
        _serviced(self, r.pump, self.dev.poll, r.clock, r.dt, seconds)

    def wheels(self) -> tuple[float, float]:
        return self.rig.fake.commanded_wheels(self.rig.clock.now())

    def release(self) -> None:
        self.rig.pair.close()


class MavlinkHarness(DriveHarness):
    name = "mavlink-pwm"

    def __init__(self) -> None:
        super().__init__()
        from drivers.mavlink_pwm.driver import MavlinkPwmBase
        from mavlink_pwm_rig import Rig
        self.rig = rig = Rig()
        self.port = rig.port = FaultyPort(rig.port)
        self.link = rig.link
        self.dt = rig.dt
        rig.driver = self.dev = build_driver(MavlinkPwmBase, rig.config, rig.clock, rig.port, rig.pump,
                                             "mavlink-under-test")

    def step(self, seconds: float = TICK) -> None:
        r = self.rig
        _serviced(self, r.pump, self.dev.poll, r.clock, r.dt, seconds)

    def wheels(self) -> tuple[float, float]:
        return self.rig.core.commanded_wheels(self.rig.clock.now())

    def release(self) -> None:
        self.rig.pair.close()


DRIVE_HARNESSES: dict[str, Callable[[], DriveHarness]] = {
    "sim": SimBaseHarness, "p2os": P2OSHarness, "kobuki": KobukiHarness, "mavlink-pwm": MavlinkHarness,
}


# ---- PanTilt -----------------------------------------------------------------------------------
class HeadHarness(Harness):
    """A head; its far side is the world's camera head (which the sim head and the VISCA fake both move)."""

    head: Any
    dt: float

    @property
    def limits(self) -> PanTiltLimits:
        return self.dev.limits

    def angles(self) -> tuple[float, float]:
        return self.head.pan, self.head.tilt

    def rates(self, seconds: float = TICK) -> tuple[float, float]:
        """Step `seconds` and return the head's mean (pan, tilt) rates over them, rad/s, as the far side moved."""
        p0, t0 = self.angles()
        self.step(seconds)
        p1, t1 = self.angles()
        return (p1 - p0) / seconds, (t1 - t0) / seconds

    def moving(self) -> bool:
        """Whether the head moves during the next tick (steps one tick)."""
        pr, tr = self.rates(TICK)
        return abs(pr) > 1e-4 or abs(tr) > 1e-4


class SimHeadHarness(HeadHarness):
    name = "sim"
    has_reader = False

    def __init__(self) -> None:
        super().__init__()
        from fakes.sim_devices import SimPanTilt
        self.clock = SimClock()
        self.world = FaultWorld()
        self.head = self.world.head
        self.dt = 0.005
        lim = PanTiltLimits(-math.radians(100), math.radians(100), -math.radians(25), math.radians(25),
                            math.radians(80), math.radians(50))
        self.dev = SimPanTilt(self.world, self.clock, lim, name="sim-pantilt")

    def _far_side(self) -> None:
        self.world.step(self.dt)
        self.clock.advance(self.dt)

    def step(self, seconds: float = TICK) -> None:
        _serviced(self, self._far_side, self.dev.poll, self.clock, self.dt, seconds)

    def pull_cable(self) -> None:
        self.world.faults.add(("pantilt", "error"))

    def cut_cable(self) -> None:
        self.world.faults.add(("pantilt", "freeze"))


class ViscaHarness(HeadHarness):
    name = "visca"

    def __init__(self) -> None:
        super().__init__()
        from drivers.visca.driver import ViscaPanTilt
        from visca_rig import Rig
        self.rig = rig = Rig()
        self.port = FaultyPort(rig.pair.driver_port)
        self.link = rig.link
        self.head = rig.world.head
        self.dt = rig.dt
        rig.cam = self.dev = build_driver(ViscaPanTilt, rig.config, rig.clock, self.port, rig.pump,
                                          "visca-under-test")

    def step(self, seconds: float = TICK) -> None:
        r = self.rig
        _serviced(self, r.pump, self.dev.poll, r.clock, r.dt, seconds)

    def release(self) -> None:
        self.rig.pair.close()


HEAD_HARNESSES: dict[str, Callable[[], HeadHarness]] = {"sim": SimHeadHarness, "visca": ViscaHarness}
