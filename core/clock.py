"""Injected time: the loop, the drivers, the fakes and the world all read one clock.

A `SimClock` only moves when the simulation runner advances it, so a scenario
is a pure function of its world file and seed and runs as fast as the CPU
allows. A `RealClock` is the monotonic wall clock. Lives in drivers/ (the
lowest layer) because drivers and fakes need it as much as robot/ does.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    """Seconds on a monotonic time line (origin arbitrary)."""

    def now(self) -> float: ...

    def sleep_until(self, t: float) -> None:
        """Return once `now() >= t` (at once if it already is)."""
        ...

    @property
    def simulated(self) -> bool: ...


class RealClock:
    """The monotonic wall clock."""

    simulated = False

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        dt = t - time.monotonic()
        if dt > 0:
            time.sleep(dt)


class SimClock:
    """A clock that moves only when told to; thread-safe reads."""

    simulated = True

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)
        self._lock = threading.Lock()

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> float:
        if dt < 0:
            raise ValueError(f"SimClock.advance: dt must be >= 0, got {dt}")
        with self._lock:
            self._t += dt
            return self._t

    def set(self, t: float) -> None:
        with self._lock:
            if t < self._t:
                raise ValueError(f"SimClock.set: time cannot go back ({t} < {self._t})")
            self._t = float(t)

    def sleep_until(self, t: float) -> None:
        """In simulation nobody waits: time jumps forward to `t`."""
        with self._lock:
            if t > self._t:
                self._t = float(t)
