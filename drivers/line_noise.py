"""Garbage on the wire, reported once per burst (issue 9, fault soak: every fault reported by name).

A parser that resynchronises skips line noise silently, which is right for
the stream and wrong for whoever has to find a bad cable: nobody hears of
it. Logging every skip would flood the log during a burst (a resync per
read). `NoiseReport` warns once when a burst starts, naming the device and
how many bytes were skipped, stays quiet while the burst goes on, and says
at INFO how many bytes the burst cost once the line has been clean for
`quiet` seconds; the next burst warns again.
"""

from __future__ import annotations

import logging

QUIET = 1.0  # s of clean line that end a burst (a garbage fault in the soak lasts 0.5 .. 2 s)


class NoiseReport:
    """Counts skipped bytes for one device and logs them once per burst (sans-I/O: fed the time)."""

    def __init__(self, name: str, log: logging.Logger, what: str = "garbage bytes", quiet: float = QUIET) -> None:
        self.name = name
        self.log = log
        self.what = what
        self.quiet = quiet
        self.total = 0          # bytes skipped since the device was opened
        self.bursts = 0         # bursts warned about
        self._burst = 0         # bytes in the burst under way (0: none)
        self._since = 0.0
        self._last = 0.0

    def skipped(self, n: int, now: float) -> None:
        """`n` bytes were just skipped: warn if this starts a burst."""
        if n <= 0:
            return
        self.poll(now)
        self.total += n
        if not self._burst:
            self.bursts += 1
            self._since = now
            self.log.warning("%s: skipped %d %s on the line (reported once per burst: quiet until the line has "
                             "been clean for %.1f s)", self.name, n, self.what, self.quiet)
        self._burst += n
        self._last = now

    def poll(self, now: float) -> None:
        """Close a burst once the line has been clean for `quiet` seconds (an INFO line with its size)."""
        if self._burst and now - self._last >= self.quiet:
            self.log.info("%s: line clean again; the burst skipped %d %s over %.1f s",
                          self.name, self._burst, self.what, self._last - self._since)
            self._burst = 0
