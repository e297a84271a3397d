"""Runners: who does the waiting for a sans-I/O protocol session (docs/design.md, "Drivers").

A `Session` is a protocol core: fed bytes and the time, it returns events,
and polled with the time, it returns the bytes due to go out (keep-alives,
retries). It never reads, writes or sleeps, so the same session runs on a
robot and in a deterministic lockstep test. A `Runner` drives one session
over one `Port` for one named device:

- `ThreadedRunner` (hardware): a reader thread blocks on the port (bounded by
  the port's own read timeout) and feeds the session; a writer thread sends
  what is queued, urgent bytes first, and services the session's deadlines.
- `LockstepRunner` (simulation): no thread. `poll(now)` drains the port
  without blocking, feeds and polls the session; writes go out at once;
  `wait()` advances the simulation through the `pump` it was given.

Whoever assembles the robot picks the runner (as gpiozero picks a pin
factory) and hands the driver a factory; the driver never asks which it got.

Any exception in a runner's thread, its port or the session (or the driver's
event handler) is recorded, never lost, and `check()` re-raises it as
`DeviceFailed` naming the device, from the driver's next `state()`/`drive()`.

A driver may set `on_failure`: it is called once, from the thread that
recorded the first failure, the moment it is recorded, so a base can put
its stop straight on the port (`write_direct`) while the port still takes
bytes, instead of waiting for the next call to find the failure.

Writes: `send()` queues a normal write; a queued write with the same `key`
is replaced by the newer one (a slow link never sends a motion command
older than one already decided). `send_urgent()` goes out before anything
queued and can drop the queued writes it supersedes (a stop must not be
followed by the drive it cancelled). Neither ever waits for the port.
"""

from __future__ import annotations

import abc
import collections
import logging
import threading
from typing import Any, Callable, Hashable, Protocol

from core.clock import Clock
from core.errors import DeviceFailed
from drivers.transport import Port

log = logging.getLogger(__name__)

EventHandler = Callable[[list, float], None]
SESSION = object()  # queue key of what the session's poll() produced: kept in order, dropped by a superseding stop
WAIT_SLICE = 0.05  # s: longest a threaded wait sleeps before re-checking for a failure or a close
JOIN_TIMEOUT = 2.0  # s: longest close() waits for a thread (a write is bounded by the port's write_timeout)


class Session(Protocol):
    """A sans-I/O protocol core (handshake, keep-alive and watchdog inside it)."""

    def feed(self, data: bytes, now: float) -> list[Any]:
        """Bytes that arrived (may be empty: time alone passed); returns the events they (or the time) caused."""
        ...

    def poll(self, now: float) -> bytes:
        """The bytes due to be sent now (keep-alives, handshake steps, retries); b"" if none."""
        ...

    @property
    def next_deadline(self) -> float | None:
        """When `poll` must next be called at the latest (clock seconds), or None if nothing is due."""
        ...


class Runner(abc.ABC):
    """Drives one session over one port for one named device; see the module docstring."""

    def __init__(self, session: Session, port: Port, clock: Clock, *, name: str,
                 on_events: EventHandler | None = None) -> None:
        self.session = session
        self.port = port
        self.clock = clock
        self.name = name
        self.on_events = on_events
        # Held while the session is fed or polled and while the driver's handler runs; a driver takes it to
        # touch the session from its own thread. Never held during port I/O.
        self.lock = threading.RLock()
        self._changed = threading.Condition(self.lock)
        self._qlock = threading.Condition(threading.Lock())  # guards only the two write queues
        self._urgent: collections.deque[bytes] = collections.deque()
        self._queue: collections.deque[tuple[Hashable | None, bytes]] = collections.deque()
        self._failure: BaseException | None = None
        self._where = ""
        self._started = False
        self._closed = False
        self._writing = False  # a write is in the port's hands right now (guarded by _qlock)
        self.writes = 0  # port writes made, for tests and benches
        self.urgent_writes = 0
        self.direct_writes = 0
        # Called once with the first failure, from the thread that recorded it (see the module docstring).
        self.on_failure: Callable[[BaseException], None] | None = None

    # ---- writes --------------------------------------------------------------
    def send(self, data: bytes, key: Hashable | None = None) -> None:
        """Queue a normal write; a still-queued write with the same `key` is replaced (never waits)."""
        self._queue_write(data, key)

    def _queue_write(self, data: bytes, key: Hashable | None) -> None:
        if not data:
            return
        with self._qlock:
            if key is not None and key is not SESSION:
                for i, (k, _) in enumerate(self._queue):
                    if k == key:
                        del self._queue[i]
                        break
            self._queue.append((key, bytes(data)))
            self._qlock.notify_all()
        self._kick()

    def send_urgent(self, data: bytes, supersedes: Hashable | None = None) -> None:
        """Write `data` before anything queued (never waits).

        With `supersedes`, queued writes with that key are dropped, and so is what
        the session queued (keep-alives re-sending the motion the stop cancels):
        nothing older than the stop may follow it onto the wire.
        """
        with self._qlock:
            if supersedes is not None:
                self._queue = collections.deque(item for item in self._queue
                                                if item[0] != supersedes and item[0] is not SESSION)
            self._urgent.append(bytes(data))
            self._qlock.notify_all()
        self._kick()

    @property
    def pending(self) -> int:
        """Writes queued and not yet handed to the port."""
        with self._qlock:
            return len(self._urgent) + len(self._queue)

    def _take(self) -> tuple[bool, bytes] | None:
        """The next write (urgent first); call with `_qlock` held."""
        if self._urgent:
            self._writing = True
            return True, self._urgent.popleft()
        if self._queue:
            self._writing = True
            return False, self._queue.popleft()[1]
        return None

    def _write_one(self, urgent: bool, data: bytes) -> None:
        try:
            self.port.write(data)
        finally:
            with self._qlock:
                self._writing = False
                self._qlock.notify_all()
        self.writes += 1
        self.urgent_writes += urgent

    def _flush_queues(self) -> None:
        """Hand every queued write to the port, urgent first (lockstep, and the threaded writer's body)."""
        while True:
            with self._qlock:
                item = self._take()
            if item is None:
                return
            self._write_one(*item)

    def write_direct(self, data: bytes) -> bool:
        """Write `data` on the port now, past the queues (the threads are gone); False if the port refused.

        For a stop after a failure: waits (briefly) for a write already in the port's
        hands so the bytes do not interleave, never raises (the port may be what died).
        """
        if not data:
            return False
        port = self.port
        if getattr(port, "closed", False):
            return False
        with self._qlock:
            self._qlock.wait_for(lambda: not self._writing, WAIT_SLICE)
        try:
            port.write(data)
        except Exception as exc:  # noqa: BLE001 - the port may be the thing that died
            log.debug("%s: direct write failed on %s (%r)", self.name, port.url, exc)
            return False
        self.direct_writes += 1
        return True

    def wait_written(self, timeout: float = JOIN_TIMEOUT) -> bool:
        """Until every queued write is in the port's hands (real seconds, bounded); False if it timed out."""
        self._kick()
        with self._qlock:
            return self._qlock.wait_for(lambda: not (self._urgent or self._queue or self._writing)
                                        or self._failure is not None or self._closed, timeout)

    def discard_input(self) -> int:
        """Read and drop what is buffered (bytes sent at a wrong baud rate); returns how many.

        Reads rather than resetting the buffer: a pty pair counts bytes read to know the line is settled.
        """
        n = 0
        while data := self.port.read_available():
            n += len(data)
        return n

    def set_baudrate(self, baud: int) -> None:
        """Change the line rate between handshake attempts: what was queued goes out at the old rate first.

        The only place that drains (tcdrain): a rate change would garble bytes still in the UART.
        """
        self.wait_written()
        self.port.drain()
        self.port.baudrate = baud
        self.discard_input()

    @abc.abstractmethod
    def _kick(self) -> None:
        """Something was queued: get it written (now, or by waking the writer)."""

    # ---- session -------------------------------------------------------------
    def _service(self, data: bytes, now: float) -> None:
        """Feed what arrived (or just the time), hand events to the driver, queue what is due."""
        with self.lock:
            events = self.session.feed(data, now)
            if events and self.on_events is not None:
                self.on_events(events, now)
            out = self.session.poll(now)
            self._changed.notify_all()
        if out:
            self._queue_write(out, SESSION)

    # ---- failure -------------------------------------------------------------
    def _record(self, exc: BaseException, where: str) -> None:
        if self._failure is None:
            self._failure, self._where = exc, where
            if not self._closed:
                # INFO, not ERROR: check() raises it (named) to the command on the device's next call, and
                # the command reports it; an ERROR here printed the same failure a second and third time
                log.info("%s: %s failed on %s: %r", self.name, where, self.port.url, exc)
                hook = self.on_failure
                if hook is not None:
                    try:
                        hook(exc)
                    except Exception as hook_exc:  # noqa: BLE001 - the first failure is what check() reports
                        log.error("%s: on_failure hook failed: %r", self.name, hook_exc)
        with self.lock:
            self._changed.notify_all()

    @property
    def failure(self) -> BaseException | None:
        """The first exception recorded (None while healthy)."""
        return self._failure

    def check(self) -> None:
        """Raise `DeviceFailed` (naming the device, caused by the original exception) if anything failed."""
        exc = self._failure
        if exc is not None:
            raise DeviceFailed.of(self.name, exc, f"{self._where} on {self.port.url}")

    # ---- lifecycle -----------------------------------------------------------
    @abc.abstractmethod
    def start(self) -> None:
        """Begin servicing the session."""

    @abc.abstractmethod
    def close(self) -> None:
        """Send what is queued (bounded), stop servicing; idempotent. The port stays open (its owner closes it)."""

    @abc.abstractmethod
    def poll(self, now: float) -> None:
        """One lockstep step (a threaded runner services itself and ignores it)."""

    @abc.abstractmethod
    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Until `predicate()` (checked under `lock`) holds or `timeout` clock seconds pass; re-raises a failure."""

    @property
    def closed(self) -> bool:
        return self._closed


RunnerFactory = Callable[..., Runner]  # (session, port, clock, *, name, on_events) -> Runner


class ThreadedRunner(Runner):
    """Hardware: a reader thread blocking on the port, a writer thread for queued writes and deadlines.

    The reader's longest block is the port's read timeout, set once when the
    port was opened (never reconfigured per read). The writer sleeps until
    something is queued or the session's `next_deadline` comes, so
    keep-alives are on time however long the reader blocks.
    """

    def __init__(self, session: Session, port: Port, clock: Clock, *, name: str,
                 on_events: EventHandler | None = None) -> None:
        super().__init__(session, port, clock, name=name, on_events=on_events)
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self._writer: threading.Thread | None = None

    def start(self) -> None:
        if self._started:
            return
        self._started = True
        try:
            self._service(b"", self.clock.now())  # the session's first bytes (a handshake step) go out at once
        except Exception as exc:  # noqa: BLE001 - recorded; check() re-raises it
            self._record(exc, "start")
        self._reader = threading.Thread(target=self._guard, args=(self._read_loop, "reader thread"),
                                        name=f"{self.name}-reader", daemon=True)
        self._writer = threading.Thread(target=self._guard, args=(self._write_loop, "writer thread"),
                                        name=f"{self.name}-writer", daemon=True)
        self._reader.start()
        self._writer.start()

    def _guard(self, body: Callable[[], None], where: str) -> None:
        try:
            body()
        except BaseException as exc:  # noqa: BLE001 - recorded and re-raised by check(), never lost
            if not self._stop.is_set():
                self._record(exc, where)
            self._stop.set()
            with self._qlock:
                self._qlock.notify_all()

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            data = self.port.read(4096)
            if self._stop.is_set():
                return
            self._service(data, self.clock.now())

    def _write_loop(self) -> None:
        while True:
            with self._qlock:
                item = self._take()
                if item is None:
                    if self._stop.is_set() or self._closing_done():
                        return
                    due = self.session.next_deadline
                    wait = WAIT_SLICE if due is None else min(WAIT_SLICE, max(0.0, due - self.clock.now()))
                    if wait > 0:
                        self._qlock.wait(wait)
                        continue
            if item is not None:
                self._write_one(*item)
            elif not self._stop.is_set():
                self._service(b"", self.clock.now())

    def discard_input(self) -> int:
        """Drop what is buffered without reading it: only the reader thread reads this port."""
        self.port.reset_input_buffer()
        return 0

    def _closing_done(self) -> bool:
        return self._closed  # close() asked and the queues are empty (checked with _qlock held)

    def _kick(self) -> None:
        pass  # send()/send_urgent() already notified the writer under _qlock

    def poll(self, now: float) -> None:
        pass  # the threads service the session on their own

    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        deadline = self.clock.now() + timeout
        with self._changed:
            while True:
                self.check()
                if predicate():
                    return True
                if self._closed:
                    return False
                left = deadline - self.clock.now()
                if left <= 0:
                    return False
                self._changed.wait(min(WAIT_SLICE, left))

    def close(self) -> None:
        if self._closed:
            return
        with self._qlock:
            self._closed = True  # the writer exits once the queues are empty
            self._qlock.notify_all()
        me = threading.current_thread()
        if self._writer is not None and self._writer is not me:
            self._writer.join(JOIN_TIMEOUT)
        self._stop.set()
        if self._reader is not None and self._reader is not me:
            self._reader.join(JOIN_TIMEOUT)
        with self.lock:
            self._changed.notify_all()


class LockstepRunner(Runner):
    """Simulation: no thread; `poll(now)` drains the port without blocking; writes go out at once.

    `pump()` advances the simulation one step (clock, world, fakes, ptys);
    `wait()` calls it and then polls, so a handshake's timeouts run on the
    simulated clock exactly as a robot's run on the wall clock.
    """

    def __init__(self, session: Session, port: Port, clock: Clock, *, name: str,
                 on_events: EventHandler | None = None, pump: Callable[[], None]) -> None:
        super().__init__(session, port, clock, name=name, on_events=on_events)
        self.pump = pump

    def start(self) -> None:
        if self._started:
            return
        self._started = True
        self.poll(self.clock.now())  # the session's first bytes (a handshake step) go out at once

    def _kick(self) -> None:
        if self._failure is not None or self._closed:
            return
        try:
            self._flush_queues()
        except Exception as exc:  # noqa: BLE001 - recorded; the driver's next call re-raises it
            self._record(exc, "write")

    def poll(self, now: float) -> None:
        if self._failure is not None or self._closed or not self._started:
            return
        try:
            self._service(self.port.read_available(), now)
        except Exception as exc:  # noqa: BLE001 - recorded; the driver's next call re-raises it
            self._record(exc, "poll")

    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        deadline = self.clock.now() + timeout
        while True:
            self.check()
            with self.lock:
                if predicate():
                    return True
            if self._closed or self.clock.now() >= deadline:
                return False
            self.pump()
            self.poll(self.clock.now())

    def close(self) -> None:
        if self._closed:
            return
        self._kick()
        self._closed = True


def lockstep(pump: Callable[[], None]) -> RunnerFactory:
    """A runner factory for simulation: every runner it makes advances the world through `pump`."""

    def make(session: Session, port: Port, clock: Clock, *, name: str,
             on_events: EventHandler | None = None) -> Runner:
        return LockstepRunner(session, port, clock, name=name, on_events=on_events, pump=pump)

    return make
