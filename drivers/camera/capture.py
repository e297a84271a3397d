"""A capture thread with newest-frame semantics, generic over "grab one frame".

Why a thread: a camera delivers frames at its own rate whether or not the
control loop is ready, and a driver's buffer of old frames is the commonest
cause of a robot steering by what it saw half a second ago. The thread reads
as fast as the device delivers, stamps each frame with the injected clock at
the moment it arrived, and keeps only the newest: a consumer that is slower
than the camera gets the freshest frame, never a queue, and the frames it
never saw are counted in `frames_dropped`.

A grab that fails (read returns nothing, device vanished) is logged and,
when a `reopen` callable is given, retried with a bounded exponential
back-off in wall-clock seconds (a device comes back in real time, whatever
the robot clock says). The thread never busy-loops and `stop()` joins it
with a timeout.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Callable, Generic, TypeVar

from core.clock import Clock

log = logging.getLogger(__name__)

T = TypeVar("T")

_SIM_POLL = 0.005  # s of wall time between looks at a simulated clock while pacing playback
_DUE_SLACK = 1e-6  # s: 0.1 + 0.1 + 0.1 > 0.3 in floating point; a frame due within a microsecond is due
_MAX_BEHIND = 1.0  # s on the clock: a paced recording further behind than this skips ahead, not bursts


class EndOfStream(Exception):
    """Raised by a grab callable when a file or folder has no more frames (not an error)."""


@dataclass(frozen=True)
class Captured(Generic[T]):
    """What one grab returned, stamped on the shared clock at capture; `seq` counts from 0."""

    payload: T
    timestamp: float
    seq: int


class FrameCapture(Generic[T]):
    """Runs `grab` in a thread and hands over only the newest result.

    `grab()` returns a payload, returns None or raises for a failed read, or
    raises `EndOfStream` when a recording is over. `reopen()` (optional)
    re-establishes the device after a failure; it may raise, and is retried
    after `retry_initial`, doubling up to `retry_max` seconds. `period`
    (seconds on `clock`) paces a recording at its frame rate; None reads as
    fast as `grab` returns, which for a live device is its own frame rate.
    `consumer_paced` grabs the next frame only once the newest was taken, so
    a recording replayed "as fast as the consumer reads" drops nothing.
    A failure before the first frame is not retried: it ends the thread so
    `open()` can report it at once.
    """

    def __init__(self, grab: Callable[[], T | None], clock: Clock, *, name: str = "camera",
                 reopen: Callable[[], None] | None = None, period: float | None = None,
                 consumer_paced: bool = False, retry_initial: float = 0.1, retry_max: float = 2.0) -> None:
        if retry_initial <= 0 or retry_max < retry_initial:
            raise ValueError(f"{name}: need 0 < retry_initial <= retry_max, got {retry_initial}, {retry_max}")
        self.name = name
        self._grab = grab
        self._reopen = reopen
        self._clock = clock
        self._period = period
        self._consumer_paced = consumer_paced
        self._retry_initial = retry_initial
        self._retry_max = retry_max
        self._delay = retry_initial
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._newest: Captured[T] | None = None
        self._taken = False
        self._captured = 0
        self._dropped = 0
        self._reconnects = 0
        self._failures = 0
        self._connected = False
        self._finished = False
        self._running = False
        self._last_error: str | None = None

    # ---- lifecycle -------------------------------------------------------
    def start(self) -> None:
        """Start the capture thread (once)."""
        if self._thread is not None:
            return
        self._running = True
        self._connected = True
        self._thread = threading.Thread(target=self._run, name=f"{self.name}-capture", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> bool:
        """Ask the thread to end and join it; False if it was stuck in a grab past `timeout` seconds."""
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        t = self._thread
        if t is None or t is threading.current_thread():
            return True
        t.join(timeout)
        if t.is_alive():
            log.warning("%s: capture thread still blocked in a read after %.1f s; leaving it behind",
                        self.name, timeout)
            return False
        return True

    # ---- consumer side ---------------------------------------------------
    def latest(self) -> Captured[T] | None:
        """The newest capture (None before the first); never blocks on the device."""
        with self._cond:
            self._take()
            return self._newest

    def wait_newer(self, after_seq: int, timeout: float) -> Captured[T] | None:
        """Block up to `timeout` wall seconds for a capture with seq > `after_seq`, and take it.

        For consumers that want a fresh frame rather than polling; returns
        None on timeout or once the thread has ended without one.
        """
        with self._cond:
            self._cond.wait_for(lambda: (self._newest is not None and self._newest.seq > after_seq)
                                or not self._running, timeout)
            if self._newest is not None and self._newest.seq > after_seq:
                self._take()
                return self._newest
            return None

    def _take(self) -> None:
        if not self._taken and self._newest is not None:
            self._taken = True
            if self._consumer_paced:
                self._cond.notify_all()  # the capture thread waits for this to grab the next frame

    def wait_first(self, timeout: float) -> bool:
        """Wait up to `timeout` wall seconds for the first frame without taking it; False if none came."""
        return self.wait_captured(1, timeout)

    def wait_captured(self, count: int, timeout: float) -> bool:
        """Wait up to `timeout` wall seconds until `count` frames were captured, without taking any."""
        with self._cond:
            self._cond.wait_for(lambda: self._captured >= count or not self._running, timeout)
            return self._captured >= count

    @property
    def frames_captured(self) -> int:
        return self._captured

    @property
    def frames_dropped(self) -> int:
        """Frames replaced by a newer one before anyone took them."""
        return self._dropped

    @property
    def reconnects(self) -> int:
        """Successful reopens after a failure."""
        return self._reconnects

    @property
    def failures(self) -> int:
        """Failed grabs and failed reopens since start."""
        return self._failures

    @property
    def last_error(self) -> str | None:
        return self._last_error

    @property
    def connected(self) -> bool:
        """False from a failed grab until a reopen succeeds."""
        return self._connected

    @property
    def finished(self) -> bool:
        """True once a recording reached its end (the last frame stays available)."""
        return self._finished

    @property
    def running(self) -> bool:
        return self._running

    # ---- capture thread --------------------------------------------------
    def _run(self) -> None:
        try:
            due: float | None = None
            while not self._stop.is_set():
                if self._consumer_paced and not self._wait_taken():
                    break
                if self._period is not None and due is not None and not self._wait_until(due):
                    break
                try:
                    payload = self._grab()
                    error = "the read returned no frame"
                except EndOfStream:
                    log.info("%s: end of recording after %d frames", self.name, self._captured)
                    self._finished = True
                    break
                except Exception as exc:  # any driver failure: the thread must survive to reconnect
                    payload, error = None, f"{type(exc).__name__}: {exc}"
                if payload is None:
                    if self._stop.is_set():
                        break
                    if not self._handle_failure(error):
                        break
                    due = None
                    continue
                now = self._clock.now()
                self._publish(payload, now)
                if self._period is not None:
                    # A recording keeps step with the clock like a camera would: after a jump of a few
                    # periods it decodes the frames it owes (newest wins); far behind, it resynchronises.
                    due = (due if due is not None else now) + self._period
                    if now - due > max(_MAX_BEHIND, 5 * self._period):
                        due = now + self._period
        finally:
            with self._cond:
                self._running = False
                self._cond.notify_all()

    def _publish(self, payload: T, now: float) -> None:
        with self._cond:
            if self._newest is not None and not self._taken:
                self._dropped += 1
            self._newest = Captured(payload, now, self._captured)
            self._captured += 1
            self._taken = False
            self._delay = self._retry_initial
            self._cond.notify_all()

    def _handle_failure(self, error: str) -> bool:
        """Record a failed grab; reconnect if allowed. False ends the thread."""
        self._failures += 1
        self._connected = False
        self._last_error = error
        if self._captured == 0:
            log.debug("%s: no first frame: %s", self.name, error)
            return False
        if self._reopen is None:
            log.error("%s: capture stopped: %s", self.name, error)
            return False
        log.warning("%s: lost the camera (%s); reconnecting", self.name, error)
        attempt = 0
        while not self._stop.wait(self._delay):
            attempt += 1
            try:
                self._reopen()
            except Exception as exc:
                self._failures += 1
                self._last_error = f"reopen failed: {type(exc).__name__}: {exc}"
                lvl = logging.INFO if attempt <= 3 or attempt % 10 == 0 else logging.DEBUG
                log.log(lvl, "%s: reconnect attempt %d failed (%s); next in %.3g s", self.name, attempt,
                        exc, min(self._delay * 2, self._retry_max))
                self._delay = min(self._delay * 2, self._retry_max)
                continue
            self._reconnects += 1
            self._connected = True
            log.info("%s: reconnected after %d attempt(s)", self.name, attempt)
            # Keep the back-off until a frame arrives: a device that opens but never delivers must not spin.
            self._delay = min(self._delay * 2, self._retry_max)
            return True
        return False

    def _wait_taken(self) -> bool:
        """Wait until the newest frame was handed over; False if stopped first."""
        with self._cond:
            self._cond.wait_for(lambda: self._newest is None or self._taken or self._stop.is_set())
        return not self._stop.is_set()

    def _wait_until(self, due: float) -> bool:
        """Wait until the clock reaches `due`; False if stopped first."""
        while not self._stop.is_set():
            remaining = due - self._clock.now()
            if remaining <= _DUE_SLACK:
                return True
            self._stop.wait(_SIM_POLL if self._clock.simulated else remaining)
        return False
