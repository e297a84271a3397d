"""stop() goes out first: never behind a pending normal write (issue 9 part 3), on the threaded runner.

A real pty whose device end stops reading fills up, so the runner's writer
is stuck inside a normal write (as at 9600 baud with a saturated line).
stop() must return at once, drop the motion command still queued, and
reach the robot before everything queued after the write in progress.
"""

from __future__ import annotations

import threading
import time

from core.clock import RealClock
from drivers.p2os.config import P2OSConfig
from drivers.p2os.driver import P2OS
from drivers.pty_pair import PtyPair
from fakes.p2os.firmware import make_fake
from fakes.runner import LockstepLink
from p2os_rig import p3dx_world

WAIT = 5.0  # s, real-time bound for thread hand-offs (never a timing assertion)


class Robot(threading.Thread):
    """The fake controller on the pty's device end, serviced every 2 ms while `reading` is set."""

    def __init__(self, pair: PtyPair, clock: RealClock) -> None:
        super().__init__(daemon=True, name="fake-p2os")
        self.world = p3dx_world()
        self.core = make_fake(self.world)
        self.link = LockstepLink(self.core, pair)
        self.clock = clock
        self.reading = threading.Event()
        self.reading.set()
        self.done = threading.Event()
        self._last = clock.now()

    def run(self) -> None:
        while not self.done.wait(0.002):
            now = self.clock.now()
            self.world.step(now - self._last)
            self._last = now
            if self.reading.is_set():
                self.link.poll(now)


def _wait(cond, limit: float = WAIT) -> bool:
    end = time.monotonic() + limit
    while not cond():
        if time.monotonic() > end:
            return False
        time.sleep(0.001)
    return True


def test_stop_jumps_a_blocked_write_and_drops_the_queued_drive():
    clock = RealClock()
    pair = PtyPair()
    robot = Robot(pair, clock)
    robot.start()
    # SIP watchdogs far away: the stop seen on the wire must be ours, not the stale-SIP stop
    cfg = P2OSConfig(port=pair.slave_path, stale_after=5.0, lost_after=10.0, command_timeout=0.0)
    drv = P2OS(cfg, clock, port=pair.open_driver_port(timeout=0.05))
    try:
        drv.open()
        drv.drive(0.3, 0.0)
        assert _wait(lambda: robot.world.body.v > 0.05)
        runner = drv._runner
        robot.reading.clear()  # the line stops taking bytes
        time.sleep(0.01)
        mark = len(robot.core.received)
        fills = 0
        for _ in range(400):  # tunes in batches until the writer is stuck inside a write and a queue builds
            for _ in range(200):
                drv.play("beep")
            fills += 200
            writes = runner.writes
            time.sleep(0.03)
            if runner.pending and runner.writes == writes:
                break
        assert runner.pending and runner.writes == writes, "the writer is not stuck: the pty never filled"
        drv.drive(0.3, 0.0)  # queued behind the stuck write
        t0 = time.perf_counter()
        drv.stop()
        stop_call = time.perf_counter() - t0
        assert runner.writes == writes, "stop() returned only after the pending write finished"
        resumed = time.perf_counter()
        robot.reading.set()

        def the_stop():  # a keep-alive VEL 300 already in the kernel before the pause may come first
            return next((r for r in robot.core.received[mark:] if r.name == "VEL" and r.value == 0), None)

        assert _wait(lambda: the_stop() is not None)
        arrived = time.perf_counter() - resumed
        assert _wait(lambda: runner.pending == 0 and runner.wait_written(0.0))  # everything queued is out
        time.sleep(0.1)  # and read by the fake
        after = robot.core.received[robot.core.received.index(the_stop()):]
        assert [r.value for r in after if r.name == "VEL"] == [0], "something older than the stop followed it"
        assert any(r.name == "SAY" for r in after), "the stop did not jump the tunes queued before it"
        assert _wait(lambda: robot.world.body.v == 0.0)
        print(f"stop() call {stop_call * 1e6:.0f} us with a write pending; on the wire {arrived * 1e3:.1f} ms "
              f"after the line resumed ({fills} tunes queued)")
    finally:
        robot.reading.set()
        drv.close()
        robot.done.set()
        robot.join(2.0)
        pair.close()
