"""FrameCapture: newest-frame handoff, stamps from the injected clock, failure, back-off and reconnect.

Grab callables here are gated by semaphores the test releases, so a
"producer faster than the consumer" is exact rather than a race.
"""

from __future__ import annotations

import logging
import threading
import time

import pytest

from drivers.camera.capture import EndOfStream, FrameCapture
from core.clock import RealClock, SimClock

WAIT = 2.0  # s: generous upper bound on any wait for the capture thread


class GatedSource:
    """Produces 0, 1, 2, ... one per permit; `called[k]` is set when grab number k starts."""

    def __init__(self, clock: SimClock | None = None, step: float = 0.0) -> None:
        self.permits = threading.Semaphore(0)
        self.calls = 0
        self.called = [threading.Event() for _ in range(64)]
        self.clock = clock
        self.step = step
        self.fail_at: set[int] = set()
        self.end_at: int | None = None

    def grab(self):
        k = self.calls
        self.calls += 1
        self.called[k].set()
        if self.end_at is not None and k >= self.end_at:
            raise EndOfStream()
        if not self.permits.acquire(timeout=WAIT):
            return None
        if k in self.fail_at:
            return None
        if self.clock is not None and self.step:
            self.clock.advance(self.step)
        return k

    def release(self, n: int, then_wait_for_call: int) -> None:
        for _ in range(n):
            self.permits.release()
        assert self.called[then_wait_for_call].wait(WAIT), f"grab {then_wait_for_call} never started"


def test_slow_consumer_gets_only_the_newest_and_drops_are_counted():
    src = GatedSource()
    cap = FrameCapture(src.grab, SimClock(), name="cam")
    cap.start()
    try:
        src.release(5, then_wait_for_call=5)  # grabs 0..4 published, grab 5 waiting
        c = cap.latest()
        assert (c.payload, c.seq) == (4, 4)
        assert cap.frames_captured == 5
        assert cap.frames_dropped == 4  # 0..3 were replaced before anyone took them
        assert cap.latest() is c and cap.frames_dropped == 4  # asking again is not a new frame
        src.release(3, then_wait_for_call=8)
        assert cap.latest().payload == 7
        assert cap.frames_dropped == 6  # 5 and 6 never handed over; 4 was taken, so not dropped
    finally:
        src.permits.release(10)
        assert cap.stop()


def test_each_frame_is_stamped_with_the_injected_clock_at_capture():
    clock = SimClock(100.0)
    src = GatedSource(clock, step=0.25)  # the clock moves while the device "exposes" each frame
    cap = FrameCapture(src.grab, clock, name="cam")
    cap.start()
    try:
        seen = []
        last = -1
        for k in range(4):
            src.permits.release()
            c = cap.wait_newer(last, WAIT)
            assert c is not None
            seen.append((c.seq, c.timestamp))
            last = c.seq
        assert seen == [(0, 100.25), (1, 100.5), (2, 100.75), (3, 101.0)]
    finally:
        src.permits.release(10)
        cap.stop()


def test_wait_newer_times_out_with_none_and_latest_is_none_before_the_first_frame():
    src = GatedSource()
    cap = FrameCapture(src.grab, SimClock(), name="cam")
    assert cap.latest() is None
    cap.start()
    try:
        assert cap.wait_newer(-1, 0.02) is None
        assert not cap.wait_first(0.02)
    finally:
        src.permits.release(10)
        cap.stop()


def test_a_failure_before_the_first_frame_ends_the_thread_with_the_error():
    def grab():
        raise OSError("VIDIOC_STREAMON: Device or resource busy")

    cap = FrameCapture(grab, SimClock(), name="cam", reopen=lambda: None)
    cap.start()
    assert not cap.wait_first(WAIT)
    assert not cap.running
    assert "Device or resource busy" in cap.last_error
    assert cap.reconnects == 0
    cap.stop()


def test_without_reopen_a_failure_stops_capture_and_keeps_the_last_frame():
    src = GatedSource()
    src.fail_at = {2}
    cap = FrameCapture(src.grab, SimClock(), name="cam")
    cap.start()
    src.permits.release(3)
    assert cap.wait_newer(0, WAIT).payload == 1
    cap.stop()  # returns once the thread has ended on the failed grab 2
    assert not cap.running and not cap.connected
    assert cap.latest().payload == 1
    assert cap.last_error == "the read returned no frame"


def test_reconnect_after_an_unplug_with_backoff_then_frames_resume():
    src = GatedSource()
    src.fail_at = {2}
    attempts: list[float] = []
    plugged_back = threading.Event()

    def reopen():
        attempts.append(time.monotonic())
        if len(attempts) < 3:
            raise OSError("No such device")
        plugged_back.set()

    cap = FrameCapture(src.grab, SimClock(), name="cam", reopen=reopen, retry_initial=0.01, retry_max=0.02)
    cap.start()
    try:
        src.permits.release(3)  # frames 0, 1, then the unplug at grab 2
        assert plugged_back.wait(WAIT)
        src.permits.release(1)
        c = cap.wait_newer(1, WAIT)
        assert c is not None and c.payload == 3 and c.seq == 2
        assert cap.reconnects == 1 and cap.connected
        assert cap.failures == 3  # the failed read and two failed reopens
        # Back-off: every retry waited at least its delay (10 ms, then 20 ms capped); never a busy loop.
        gaps = [b - a for a, b in zip(attempts, attempts[1:])]
        assert all(g >= 0.019 for g in gaps), gaps
    finally:
        src.permits.release(10)
        cap.stop()


def test_backoff_doubles_up_to_its_cap(caplog):
    src = GatedSource()
    src.fail_at = {1}
    sixth = threading.Event()
    n = [0]

    def reopen():
        n[0] += 1
        if n[0] >= 6:
            sixth.set()
        raise OSError("gone")

    caplog.set_level(logging.DEBUG, logger="drivers.camera.capture")
    cap = FrameCapture(src.grab, SimClock(), name="cam", reopen=reopen, retry_initial=0.001, retry_max=0.004)
    cap.start()
    src.permits.release(2)
    assert sixth.wait(WAIT)
    cap.stop()
    nexts = [r.getMessage().rsplit("next in ", 1)[1] for r in caplog.records if "next in" in r.getMessage()]
    assert nexts[:5] == ["0.002 s", "0.004 s", "0.004 s", "0.004 s", "0.004 s"]
    assert "reopen failed" in cap.last_error and "gone" in cap.last_error


def test_end_of_stream_sets_finished_and_keeps_the_last_frame():
    src = GatedSource()
    src.end_at = 2
    cap = FrameCapture(src.grab, SimClock(), name="cam", reopen=lambda: None)
    cap.start()
    src.permits.release(2)
    assert cap.wait_newer(0, WAIT).payload == 1
    assert cap.wait_newer(1, WAIT) is None  # the thread ended: no newer frame, no hang
    assert cap.finished and not cap.running
    assert cap.latest().payload == 1
    assert cap.failures == 0 and cap.reconnects == 0
    cap.stop()


def test_period_paces_frames_by_the_injected_clock():
    clock = SimClock()
    k = [0]

    def grab():
        k[0] += 1
        return k[0]

    cap = FrameCapture(grab, clock, name="cam", period=0.1)
    cap.start()
    try:
        assert cap.wait_newer(-1, WAIT).timestamp == 0.0
        assert cap.wait_newer(0, 0.05) is None  # the simulated clock has not moved: no second frame
        clock.advance(0.1)
        c = cap.wait_newer(0, WAIT)
        assert c is not None and c.seq == 1 and c.timestamp == pytest.approx(0.1)
        assert cap.frames_captured == 2
    finally:
        cap.stop()


def test_stop_reports_a_thread_stuck_in_a_read_and_real_clock_works():
    gate = threading.Event()
    started = threading.Event()

    def grab():
        started.set()
        gate.wait(WAIT)
        return None

    cap = FrameCapture(grab, RealClock(), name="cam")
    cap.start()
    assert started.wait(WAIT)
    assert cap.stop(timeout=0.02) is False
    gate.set()
    assert cap.stop(timeout=WAIT) is True


def test_bad_backoff_bounds_are_refused():
    with pytest.raises(ValueError, match="retry_initial"):
        FrameCapture(lambda: 1, SimClock(), retry_initial=1.0, retry_max=0.5)


def test_consumer_paced_capture_hands_over_every_frame_once_and_reads_one_ahead_at_most():
    k = [0]

    def grab():
        k[0] += 1
        return k[0]

    cap = FrameCapture(grab, SimClock(), name="cam", consumer_paced=True)
    cap.start()
    try:
        got = []
        last = -1
        for _ in range(10):
            c = cap.wait_newer(last, WAIT)
            got.append(c.payload)
            last = c.seq
            assert cap.frames_captured <= len(got) + 1
        assert got == list(range(1, 11))
        assert cap.frames_dropped == 0
        assert not cap.wait_captured(13, 0.02)  # nobody took frame 11: no frame 12, let alone 13
    finally:
        cap.stop()
