"""The one live status line shown on a terminal during `robot run`."""

from __future__ import annotations

import logging
import math
import time
from typing import Callable, TextIO

from robot.loop import TickRecord


class StatusLine:
    """Rewrites one terminal line at most `hz` times per wall second; silent when not a terminal."""

    def __init__(self, stream: TextIO, sim_factor: Callable[[], float | None] | None = None,
                 hz: float = 5.0, enabled: bool | None = None) -> None:
        self.stream = stream
        self.enabled = stream.isatty() if enabled is None else enabled
        self.sim_factor = sim_factor
        self.period = 1.0 / hz
        self._last_wall = 0.0
        self._ticks: list[float] = []
        self._shown = False

    def __call__(self, rec: TickRecord) -> None:
        self._ticks.append(rec.now)
        if len(self._ticks) > 50:
            del self._ticks[:-50]
        if not self.enabled:
            return
        wall = time.monotonic()
        if wall - self._last_wall < self.period:
            return
        self._last_wall = wall
        self.stream.write("\r" + self.render(rec) + "\x1b[K")
        self.stream.flush()
        self._shown = True

    def rate(self) -> float:
        t = self._ticks
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0

    def render(self, rec: TickRecord) -> str:
        target = rec.percept.followed if rec.percept is not None else None
        if target is not None:
            dist = "?" if target.distance is None else f"{target.distance:.2f} m"
            tgt = f"bearing {math.degrees(target.bearing):+5.1f} deg, distance {dist}"
        else:
            tgt = "no target"
        bat = rec.base.battery_voltage
        bat_s = f"{bat:.1f} V" if bat is not None else (
            f"{rec.base.battery_fraction * 100:.0f} %" if rec.base.battery_fraction is not None else "n/a")
        parts = [f"t {rec.now:6.1f} s", f"{rec.state_name:<9}", f"{self.rate():5.1f} Hz", tgt, f"battery {bat_s}"]
        factor = self.sim_factor() if self.sim_factor else None
        if factor is not None:
            parts.append(f"sim x{factor:.1f}")
        return " | ".join(parts)

    def close(self) -> None:
        self.detach_log()
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
            self._shown = False

    def clear(self) -> None:
        """Blank the live line, so a log line or message printed next starts at column 0 on its own line."""
        if self._shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._shown = False  # redrawn at the next tick

    def filter(self, record: logging.LogRecord) -> bool:
        """As a logging filter on a handler writing to this stream: clear the line before the record."""
        self.clear()
        return True

    def attach_log(self) -> None:
        """Clear the line before every log record that goes to the same stream (log lines ran into it)."""
        self._handlers = [h for h in logging.getLogger().handlers
                          if getattr(h, "stream", None) is self.stream]
        for h in self._handlers:
            h.addFilter(self)

    def detach_log(self) -> None:
        for h in getattr(self, "_handlers", []):
            h.removeFilter(self)
        self._handlers = []
