"""The simulation runner: world, byte-level fakes, drivers and the loop, stepped in lockstep or in real time.

Per step: the clock advances, the world moves, each fake reads what its
driver wrote and writes what its firmware would have sent in that interval,
the ptys settle, each driver and simulated device drains its input, and,
when a tick is due, the loop runs and its commands go out.

Two ways to run the same steps (docs/design.md, "Time and I/O"):

- LOCKSTEP (a `SimClock`): the runner advances the clock by `step` s per
  step. One thread, no sleeps, no races: a scenario is a pure function of
  its world file and seed, and runs as fast as the CPU allows.
- REAL TIME (a `WallClock`, chosen by `build_robot` when any device is real
  hardware, e.g. a real P2OS base with a rendered camera): the clock runs
  on its own, because a real driver's handshake and watchdog timeouts must
  mean seconds. Each step waits until at least `step` s of wall time have
  passed since the last one, then advances the world by the time that
  really went by (in slices of about `step` s, so the kinematics keep
  their resolution after a long blocking call). Lockstep drivers and fakes
  work unchanged: they are polled with the clock's time, as before.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any, Callable

from core.clock import Clock
from drivers.interfaces import Pollable
from drivers.pty_pair import PtyPair

log = logging.getLogger(__name__)


class WallClock:
    """The monotonic wall clock, counted in seconds from when it was made.

    Real time for a simulation that includes real hardware: it starts at 0
    like a `SimClock`, so the world's time (and the world file's scripted
    fault times) line up with the clock every device reads.
    """

    simulated = False

    def __init__(self, monotonic: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        # Both injectable so the pacing logic can be tested against a scripted clock, not the machine's load.
        self._monotonic = monotonic
        self._sleep = sleep
        self._t0 = monotonic()

    def now(self) -> float:
        return self._monotonic() - self._t0

    def sleep_until(self, t: float) -> None:
        dt = t - self.now()
        if dt > 0:
            self._sleep(dt)


class BodyFromOdometry:
    """A real base in a simulated world: the world's body goes where the base's own odometry says it went.

    With a real base and a rendered camera, the camera sees the simulated body;
    if nothing moved that body, the picture would never change while the real
    base turned and drove (the loop would run open loop and the summary would
    score a target that never moved in the frame). So each step the body is
    put at its start pose in the world plus the base's displacement since the
    first report, turned into the world frame. The body keeps the base's
    reported speeds, so the world's own step between reports carries it on.
    """

    def __init__(self, world: Any, base: Any) -> None:
        self.world = world
        self.base = base
        self._origin: tuple[Any, tuple[float, float, float]] | None = None

    def poll(self, now: float) -> None:
        try:
            st = self.base.state()
        except Exception:  # the base's own errors surface through the loop, not through the world
            return
        if not math.isfinite(st.timestamp):
            return  # no report yet
        b = self.world.body
        if self._origin is None:
            self._origin = (st.pose, (b.x, b.y, b.theta))
        odom0, (x0, y0, th0) = self._origin
        rot = th0 - odom0.theta
        dx, dy = st.pose.x - odom0.x, st.pose.y - odom0.y
        c, s = math.cos(rot), math.sin(rot)
        b.x, b.y = x0 + c * dx - s * dy, y0 + s * dx + c * dy
        b.theta = math.atan2(math.sin(th0 + st.pose.theta - odom0.theta), math.cos(th0 + st.pose.theta - odom0.theta))
        b.v = b.cmd_v = st.v
        b.w = b.cmd_w = st.w


class SimRunner:
    """Owns the order of things within one simulation step; real time when the clock is not simulated."""

    def __init__(self, clock: Clock, world: Any, step: float) -> None:
        if step <= 0:
            raise ValueError(f"SimRunner: step must be > 0 s, got {step}")
        self.clock = clock
        self.world = world
        self.step_s = float(step)
        self.realtime = not getattr(clock, "simulated", True)
        # real time: the world's own time, so the first step brings it level with the clock
        self._last = float(getattr(world, "time", clock.now()))
        self.links: list[Pollable] = []  # byte-level fakes (fakes.runner.LockstepLink)
        self.pairs: list[PtyPair] = []
        self.devices: list[Pollable] = []  # drivers in lockstep mode and interface-level fakes
        self.link_device: dict[int, str] = {}  # id(link) -> "base" / "pantilt", for scripted faults
        self.observers: list = []  # called with the time after every step (ground-truth metrics)

    def add_link(self, link: Pollable, pair: PtyPair, device: str = "") -> None:
        self.links.append(link)
        self.pairs.append(pair)
        if device:
            self.link_device[id(link)] = device

    def _apply_faults(self, now: float) -> None:
        """The world file's scripted faults, for byte-level fakes: freeze = the device goes silent, error = cable pulled."""
        faults = self.world.active_faults(now) if hasattr(self.world, "active_faults") else set()
        for link in self.links:
            dev = self.link_device.get(id(link))
            if not dev:
                continue
            link.muted = (dev, "freeze") in faults
            if (dev, "error") in faults and getattr(link, "alive", False):
                log.info("fault: %s cable pulled at %.3f s", dev, now)
                link.hang_up()

    def add_device(self, dev: Pollable) -> None:
        self.devices.append(dev)

    def settle(self) -> None:
        for p in self.pairs:
            p.settle()

    def _advance(self) -> float:
        """Move the clock (lockstep) or wait for it (real time), and the world with it; returns the new time."""
        if not self.realtime:
            now = self.clock.advance(self.step_s)  # type: ignore[attr-defined]
            self.world.step(self.step_s)
            return now
        self.clock.sleep_until(self._last + self.step_s)
        now = self.clock.now()
        dt, self._last = now - self._last, now
        n = max(1, round(dt / self.step_s))  # equal slices of about one step each
        for _ in range(n):
            self.world.step(dt / n)
        return now

    def pump(self) -> None:
        """One step of everything but the drivers and the loop (what a driver calls while it waits for a reply)."""
        self.settle()
        now = self._advance()
        if self.link_device:
            self._apply_faults(now)
        for link in self.links:
            link.poll(now)
        self.settle()

    def step(self) -> float:
        """One whole step; returns the new time (in real time, at least `step` s after the last one)."""
        self.pump()
        now = self.clock.now()
        for dev in self.devices:
            dev.poll(now)
        for obs in self.observers:
            obs(now)
        return now

    def run_until(self, t: float) -> float:
        """Step until the clock reaches `t` (s); returns the time. How a bench command waits with a runner."""
        eps = self.step_s * 1e-6
        now = self.clock.now()
        while now < t - eps:
            now = self.step()
        return now

    def close(self) -> None:
        for p in self.pairs:
            p.close()


def wait_on(clock: Clock, runner: SimRunner | None, timeout: float, until: Any = None, poll: float = 0.02) -> bool:
    """Let `timeout` s pass on the robot's clock (or less, once `until()` is true); returns whether it came true.

    With a runner the simulated devices are stepped meanwhile (lockstep: as
    fast as the CPU allows; real time: paced by the wall clock); without one,
    the real drivers' own threads do the work and this only waits, polling
    `until` every `poll` s.
    """
    deadline = clock.now() + timeout
    eps = runner.step_s * 1e-6 if runner is not None else 0.0  # as run_until: float steps land a hair short
    while True:
        if until is not None and until():
            return True
        now = clock.now()
        if now >= deadline - eps:
            return until is None
        if runner is not None:
            runner.run_until(min(deadline, now + poll))
        else:
            clock.sleep_until(min(deadline, now + poll))
