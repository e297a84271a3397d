"""drivers.runner: both runners drive a session over a real pty; failures surface from check(), naming the device."""

from __future__ import annotations

import threading
import time

import pytest

from core.clock import RealClock, SimClock
from core.errors import DeviceFailed, PortError
from drivers.pty_pair import PtyPair
from drivers.runner import SESSION, LockstepRunner, ThreadedRunner, lockstep

WAIT = 5.0  # s, generous real-time bound for thread hand-offs (never a timing assertion)


class LineSession:
    """A tiny line protocol: every received line is an event; b"PING\\n" every `interval` s."""

    def __init__(self, interval: float = 0.5) -> None:
        self.interval = interval
        self._buf = b""
        self._next: float | None = None
        self.fed: list[float] = []
        self.explode_on: bytes | None = None

    def feed(self, data: bytes, now: float) -> list[bytes]:
        self.fed.append(now)
        self._buf += data
        *lines, self._buf = self._buf.split(b"\n")
        if self.explode_on is not None and self.explode_on in lines:
            raise ValueError(f"session cannot parse {self.explode_on!r}")
        return lines

    def poll(self, now: float) -> bytes:
        if self._next is None:
            self._next = now + self.interval
            return b"HELLO\n"
        if now >= self._next:
            self._next = now + self.interval
            return b"PING\n"
        return b""

    @property
    def next_deadline(self) -> float | None:
        return self._next


def _read_until(pair: PtyPair, n: int, timeout: float = WAIT) -> bytes:
    got = b""
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        chunk = pair.read()
        got += chunk
        if not chunk:
            time.sleep(0.001)
    return got


class LockstepRig:
    def __init__(self) -> None:
        self.pair = PtyPair()
        self.port = self.pair.open_driver_port(timeout=0.05)
        self.clock = SimClock()
        self.session = LineSession()
        self.events: list[tuple[bytes, float]] = []
        self.pumps = 0
        self.runner = lockstep(self.pump)(self.session, self.port, self.clock, name="toy", on_events=self.on_events)
        self.replies: dict[bytes, bytes] = {}

    def on_events(self, events: list[bytes], now: float) -> None:
        self.events += [(e, now) for e in events]

    def pump(self) -> None:
        """The device: answers each line it got with its reply, one step later."""
        self.clock.advance(0.01)
        self.pair.settle()
        for line in self.pair.read().split(b"\n"):
            if line in self.replies:
                self.pair.write(self.replies[line])
        self.pair.settle()
        self.pumps += 1

    def close(self) -> None:
        self.runner.close()
        self.port.close()
        self.pair.close()


@pytest.fixture
def lrig():
    r = LockstepRig()
    yield r
    r.close()


def test_lockstep_feeds_events_and_sends_keepalives_by_the_clock(lrig):
    assert isinstance(lrig.runner, LockstepRunner)
    lrig.runner.start()
    lrig.pair.write(b"one\ntwo\nthr")
    lrig.pair.settle()
    lrig.runner.poll(0.0)
    assert [e for e, _ in lrig.events] == [b"one", b"two"]  # the half line waits for the rest
    lrig.pair.settle()
    assert lrig.pair.read() == b"HELLO\n"
    for t in (0.1, 0.2, 0.49):
        lrig.runner.poll(t)
    lrig.pair.settle()
    assert lrig.pair.read() == b""  # nothing due before the deadline
    lrig.runner.poll(0.5)
    lrig.pair.settle()
    assert lrig.pair.read() == b"PING\n"
    assert lrig.session.next_deadline == pytest.approx(1.0)


def test_lockstep_wait_pumps_the_simulation_until_the_reply(lrig):
    lrig.runner.start()
    lrig.replies[b"HELLO"] = b"WORLD\n"
    lrig.runner.poll(lrig.clock.now())  # sends HELLO
    assert lrig.runner.wait(lambda: any(e == b"WORLD" for e, _ in lrig.events), timeout=1.0)
    assert 1 <= lrig.pumps <= 3
    # nobody answers PING: the wait gives up on the simulated clock, not the wall clock
    t0 = lrig.clock.now()
    assert not lrig.runner.wait(lambda: any(e == b"PONG" for e, _ in lrig.events), timeout=0.2)
    assert lrig.clock.now() == pytest.approx(t0 + 0.2, abs=0.011)


def test_lockstep_failure_in_the_handler_is_re_raised_naming_the_device(lrig):
    lrig.runner.start()

    def broken(events, now):
        raise KeyError("unexpected event")

    lrig.runner.on_events = broken
    lrig.pair.write(b"x\n")
    lrig.pair.settle()
    lrig.runner.poll(0.0)  # recorded, not raised into the simulation runner
    for _ in range(2):  # and it stays failed
        with pytest.raises(DeviceFailed, match=r"toy: poll on /dev/pts/\d+ failed: KeyError") as info:
            lrig.runner.check()
        assert isinstance(info.value.__cause__, KeyError) and info.value.device == "toy"


def test_lockstep_pulled_cable_is_recorded(lrig):
    lrig.runner.start()
    lrig.pair.hang_up()
    lrig.runner.send(b"PING\n")
    lrig.runner.poll(0.0)
    with pytest.raises(DeviceFailed, match="toy") as info:
        lrig.runner.check()
    assert isinstance(info.value.__cause__, PortError)


# ---- threaded ---------------------------------------------------------------------


class ThreadRig:
    def __init__(self, write_timeout: float = 1.0, interval: float = 0.05) -> None:
        self.pair = PtyPair()
        self.port = self.pair.open_driver_port(timeout=0.05)
        self.port.raw.write_timeout = write_timeout
        self.clock = RealClock()
        self.session = LineSession(interval)
        self.events: list[bytes] = []
        self.runner = ThreadedRunner(self.session, self.port, self.clock, name="toy", on_events=self.on_events)

    def on_events(self, events: list[bytes], now: float) -> None:
        self.events += events

    def close(self) -> None:
        self.runner.close()
        self.port.close()
        self.pair.close()


@pytest.fixture
def trig():
    r = ThreadRig()
    yield r
    r.close()


def test_threaded_runner_feeds_events_and_keeps_the_link_alive(trig):
    trig.runner.start()
    trig.pair.write(b"alpha\nbeta\n")
    assert trig.runner.wait(lambda: trig.events == [b"alpha", b"beta"], timeout=WAIT)
    got = _read_until(trig.pair, len(b"HELLO\nPING\nPING\n"))
    assert got.startswith(b"HELLO\nPING\nPING\n")  # keep-alives come from the deadline, not from traffic


@pytest.mark.parametrize("where", ["handler", "session"])
def test_threaded_failure_is_recorded_and_re_raised_naming_the_device(trig, where):
    if where == "handler":
        def broken(events, now):
            raise ZeroDivisionError("bug in the driver's handler")
        trig.runner.on_events = broken
        trig.pair.write(b"anything\n")
        cause = ZeroDivisionError
    else:
        trig.session.explode_on = b"garbage"
        trig.pair.write(b"garbage\n")
        cause = ValueError
    trig.runner.start()
    with pytest.raises(DeviceFailed, match=r"toy: reader thread on /dev/pts/\d+ failed") as info:
        trig.runner.wait(lambda: False, timeout=WAIT)
    assert isinstance(info.value.__cause__, cause)
    with pytest.raises(DeviceFailed):  # every later call reports it too
        trig.runner.check()


def test_threaded_pulled_cable_is_recorded(trig):
    trig.runner.start()
    _read_until(trig.pair, len(b"HELLO\n"))
    trig.pair.hang_up()
    with pytest.raises(DeviceFailed, match="toy") as info:
        trig.runner.wait(lambda: False, timeout=WAIT)
    assert isinstance(info.value.__cause__, PortError)


def test_close_sends_what_is_queued_and_stops_the_threads(trig):
    trig.runner.start()
    trig.runner.send(b"last\n")
    trig.runner.close()
    trig.runner.close()  # idempotent
    got = _read_until(trig.pair, len(b"HELLO\n") + len(b"last\n"))
    assert b"last\n" in got
    assert not [t for t in threading.enumerate() if t.name.startswith("toy-")]


def test_urgent_write_jumps_a_blocked_write_and_drops_what_it_supersedes():
    r = ThreadRig(write_timeout=10.0, interval=1000.0)
    try:
        r.runner.start()
        assert _read_until(r.pair, 6) == b"HELLO\n"
        big = b"B" * (1 << 20)  # far more than a pty holds: the writer sticks inside this write
        r.runner.send(big)
        deadline = time.monotonic() + WAIT
        while r.runner.pending and time.monotonic() < deadline:
            time.sleep(0.001)
        writes = r.runner.writes
        r.runner.send(b"drive 1\n", key="motion")
        r.runner.send(b"drive 2\n", key="motion")  # replaces drive 1 while both wait
        r.runner.send(b"tune\n")
        r.runner._queue_write(b"keepalive drive 2\n", SESSION)  # as the session queues a keep-alive
        r.runner.send_urgent(b"STOP\n", supersedes="motion")
        assert r.runner.writes == writes and r.runner.pending == 2  # returned at once; the big write still pends
        got = _read_until(r.pair, len(big) + len(b"STOP\ntune\n"))
        assert got == big + b"STOP\ntune\n"  # first after the write in progress; the drives are gone
    finally:
        r.close()
