"""The operator's stop (a latch around the behaviour that turns every later command into a stop) and hand driving.

Why a latch and not a one-off stop: the next tick would drive again. The
behaviour keeps being stepped (its state and reasons stay live on the page);
only the command that reaches the drivers is replaced. The same wrapper
lets the page's arrow keys drive by hand (`override`), under the stop.
"""

from __future__ import annotations

import threading
from typing import Any

from behaviours.types import Command


class StopLatch:
    """Wraps a behaviour; once `trip()`ped every command is a stop (head rates zeroed too)."""

    def __init__(self, behaviour: Any, on_first_stop: Any = None, override: Any = None) -> None:
        self.inner = behaviour
        self.override = override  # (now, state) -> Command or None: the operator driving by hand
        self._tripped = threading.Event()
        self.reason = ""
        self.on_first_stop = on_first_stop  # called in the tick's thread with the time of the first stopped tick
        self._reported = False

    def trip(self, reason: str = "operator stop") -> None:
        self.reason = reason
        self._tripped.set()

    @property
    def tripped(self) -> bool:
        return self._tripped.is_set()

    def step(self, percept, state, now, head=None) -> Command:
        cmd = self.inner.step(percept, state, now, head)
        if self._tripped.is_set():
            if not self._reported:
                self._reported = True
                if self.on_first_stop is not None:
                    self.on_first_stop(now)
            return Command(0.0, 0.0, pan_rate=0.0 if head is not None else None,
                           tilt_rate=0.0 if head is not None else None, reason=self.reason)
        manual = self.override(now, state) if self.override is not None else None
        return cmd if manual is None else manual

    @property
    def state_name(self) -> str:
        return self.inner.state_name

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


__all__ = ["StopLatch"]
