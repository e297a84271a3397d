"""Summary times count from the first tick, not from assembly (issue 10): a slow start is not slow finding."""

from __future__ import annotations

from behaviours.types import Command
from core.types import BaseState
from robot.loop import TickRecord
from robot.metrics import Metrics
from vision.types import Percept, Rect, TargetEstimate


def _tick(t: float, seen: bool) -> TickRecord:
    target = TargetEstimate(1, Rect(10, 10, 5, 5), (12.0, 12.0), 25.0, 0.0, 0.0, 1.5)
    percept = Percept(t, 0, (target,) if seen else (), 1 if seen else None)
    return TickRecord(t, "follow" if seen else "search", percept, BaseState(t), Command(), 0.001, False)


def test_time_to_acquire_counts_from_the_first_tick_and_the_start_delay_is_reported() -> None:
    m = Metrics(1.5, 0.1)
    m.start = 0.0  # the summary's origin, as `robot run` sets it: world time 0
    t = 5.67  # opening the devices (a slow import, a handshake, a board's boot) took this long
    while t < 6.0:
        m(_tick(t, seen=False))
        t += 0.05
    m(_tick(6.0, seen=True))
    s = m.summary(ticks=8, overruns=0)
    assert s["time_to_acquire_s"] == 0.33
    assert s["first_tick_s"] == 5.67


def test_without_an_origin_the_first_tick_is_both() -> None:
    m = Metrics(1.5, 0.1)
    for i in range(4):
        m(_tick(10.0 + 0.1 * i, seen=i == 3))
    s = m.summary(ticks=4, overruns=0)
    assert s["time_to_acquire_s"] == 0.3 and s["first_tick_s"] == 0.0
