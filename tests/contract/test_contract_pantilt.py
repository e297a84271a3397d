"""The `PanTilt` contract (issue 9 part 6), run against the simulated head and the VISCA driver against
its byte-level fake over a pty. Motion is measured on the FAR side: the world's camera head, which both
the simulated head and the fake VISCA camera move.
"""

from __future__ import annotations

import math

import pytest

from core import errors
from core.errors import DeviceClosed, DeviceError
from harness import TICK

HUGE = 1e9


def within(value: float, limit: float) -> bool:
    return abs(value) <= limit * 1.02 + 0.01


def device_failed() -> type[BaseException]:
    cls = getattr(errors, "DeviceFailed", None)
    assert cls is not None, "core.errors has no DeviceFailed (issue 9 part 2: the runner's recorded failure)"
    return cls


def test_open_and_close_are_idempotent_and_close_leaves_the_head_still(head) -> None:
    head.dev.open()
    head.dev.move_rate(0.3, 0.2)
    head.step(3 * TICK)
    assert head.moving()
    head.dev.close()
    head.dev.close()
    head.step(2 * TICK)
    assert not head.moving()


def test_use_after_close_raises_device_closed(head) -> None:
    head.dev.close()
    for call in (lambda: head.dev.move_to(0.1, 0.0), lambda: head.dev.move_rate(0.1, 0.0),
                 lambda: head.dev.position(), lambda: head.dev.open()):
        with pytest.raises(DeviceClosed, match=head.dev.name):
            call()
    head.dev.stop()  # safe at any time


@pytest.mark.parametrize("move", ["rate", "to"])
@pytest.mark.parametrize("bad", [(math.nan, 0.0), (0.0, math.inf), (0.2, -math.inf)], ids=["nan", "inf", "finite-inf"])
def test_a_non_finite_move_is_a_stop(head, move, bad) -> None:
    head.dev.move_rate(0.3, 0.2)
    head.step(3 * TICK)
    assert head.moving()
    (head.dev.move_rate if move == "rate" else head.dev.move_to)(*bad)  # no exception: a stop
    head.step(2 * TICK)
    assert not head.moving(), f"{head.name}: move_{move}{bad} left the head moving"


@pytest.mark.parametrize("rate", [(HUGE, 0.0), (-HUGE, 0.0), (0.0, HUGE), (0.0, -HUGE)], ids=["p", "-p", "t", "-t"])
def test_rates_beyond_the_limits_are_clipped(head, rate) -> None:
    lim = head.limits
    head.dev.move_rate(*rate)
    head.step(TICK)
    peak = 0.0
    for _ in range(5):
        pr, tr = head.rates(TICK)
        peak = max(peak, abs(pr), abs(tr))
        assert within(pr, lim.max_pan_rate) and within(tr, lim.max_tilt_rate), f"{head.name}: {(pr, tr)} rad/s"
    assert peak > 0.05  # clipped, not refused


def test_positions_beyond_the_limits_are_clipped(head) -> None:
    lim = head.limits
    head.dev.move_to(HUGE, -HUGE)
    head.step(100 * TICK)
    pan, tilt = head.angles()
    assert pan == pytest.approx(lim.pan_max, abs=0.02) and tilt == pytest.approx(lim.tilt_min, abs=0.02)


def test_stop_overtakes_a_move_still_pending_in_the_same_tick(head) -> None:
    head.dev.move_rate(0.3, 0.0)
    head.step(3 * TICK)
    head.dev.move_to(1.0, 0.3)  # queued behind nothing yet, or behind the running drive
    head.dev.stop()
    head.step(2 * TICK)
    assert not head.moving()
    head.step(10 * TICK)
    assert not head.moving()


def test_a_reader_failure_surfaces_from_the_next_call_naming_the_device(head) -> None:
    if not head.has_reader:
        pytest.skip(f"{head.name}: no reader of its own")
    failed = device_failed()
    head.dev.move_rate(0.3, 0.0)
    head.step(2 * TICK)
    head.break_reader()
    head.step(2 * TICK)
    with pytest.raises(failed, match=head.dev.name):
        head.dev.position()
    with pytest.raises(failed, match=head.dev.name):
        head.dev.move_rate(0.1, 0.0)


def test_a_reader_failure_stops_the_head_within_one_tick_of_the_next_call(head) -> None:
    """The loop reads position() every tick: that call raises, and the device itself stops the head."""
    if not head.has_reader:
        pytest.skip(f"{head.name}: no reader of its own")
    head.dev.move_rate(0.3, 0.0)
    head.step(3 * TICK)
    head.break_reader()
    head.step(TICK)
    with pytest.raises(DeviceError):
        head.dev.position()
    head.step(TICK)  # the stop is on the far side
    assert not head.moving(), f"{head.name}: the reader died and the head runs on"


def test_a_pulled_cable_is_reported_within_the_base_timeout(head) -> None:
    head.dev.move_rate(0.3, 0.0)
    head.step(2 * TICK)
    head.pull_cable()
    for _ in range(int(round(0.5 / TICK)) + 1):
        try:
            head.dev.position()
            head.dev.move_rate(0.3, 0.0)
        except DeviceError as exc:
            assert head.dev.name in str(exc) or getattr(getattr(head, "port", None), "url", "?") in str(exc), exc
            return
        head.step(TICK)
    pytest.fail(f"{head.name}: cable pulled 0.5 s ago and every call still succeeds")
