"""The `DriveBase` contract (issue 9 part 6), run against every base: the simulated one and each real driver
against its byte-level fake over a pty. Every motion is measured on the FAR side (the fake firmware's wheel
set-point, or the simulated body's command), independent of the driver.
"""

from __future__ import annotations

import math

import pytest

from core import errors
from core.errors import DeviceClosed, DeviceError
from harness import BASE_TIMEOUT, TICK

STILL = 1e-3  # m/s or rad/s
HUGE = 1e9


def within(value: float, limit: float) -> bool:
    """|value| <= limit, allowing for the wire's units (P2OS: whole mm/s and deg/s)."""
    return abs(value) <= limit * 1.02 + 0.01


def stopped(h) -> bool:
    v, w = h.wheels()
    return abs(v) <= STILL and abs(w) <= STILL


def hold(h, v: float, w: float, seconds: float) -> None:
    """Command (v, w) every tick for `seconds`, as the loop does."""
    for _ in range(int(round(seconds / TICK))):
        h.dev.drive(v, w)
        h.step(TICK)


def device_failed() -> type[BaseException]:
    cls = getattr(errors, "DeviceFailed", None)
    assert cls is not None, "core.errors has no DeviceFailed (issue 9 part 2: the runner's recorded failure)"
    return cls


def test_open_and_close_are_idempotent_and_close_leaves_the_wheels_stopped(base) -> None:
    base.dev.open()  # already open: nothing happens
    hold(base, 0.2, 0.3, 0.5)
    assert not stopped(base)
    base.dev.close()
    base.dev.close()
    base.step(TICK)  # the far side reads what close() sent
    assert stopped(base)
    assert base.dev.closed


def test_use_after_close_raises_device_closed(base) -> None:
    hold(base, 0.1, 0.0, 0.2)
    base.dev.close()
    with pytest.raises(DeviceClosed, match=base.dev.name):
        base.dev.drive(0.1, 0.0)
    with pytest.raises(DeviceClosed, match=base.dev.name):
        base.dev.state()
    with pytest.raises(DeviceClosed, match=base.dev.name):
        base.dev.open()
    base.dev.stop()  # stop is safe at any time, even after close


@pytest.mark.parametrize("bad", [(math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (0.0, -math.inf),
                                 (math.nan, math.inf), (0.3, math.nan), (math.inf, 0.3)],
                         ids=["nan-v", "nan-w", "inf-v", "-inf-w", "nan-inf", "finite-v-nan-w", "inf-v-finite-w"])
def test_a_non_finite_command_is_a_stop(base, bad) -> None:
    hold(base, 0.2, 0.3, 0.5)
    assert not stopped(base)
    base.dev.drive(*bad)  # the agreed template method: no exception, a stop (logged once), the finite half too
    base.step(TICK)
    assert stopped(base), f"{base.name}: drive{bad} left the wheels at {base.wheels()}"


@pytest.mark.parametrize("cmd", [(HUGE, 0.0), (-HUGE, 0.0), (0.0, HUGE), (0.0, -HUGE), (HUGE, -HUGE),
                                 (1.7976931348623157e308, 1.7976931348623157e308)],
                         ids=["v", "-v", "w", "-w", "v-w", "float-max"])
def test_commands_beyond_the_limits_are_clipped_to_them(base, cmd) -> None:
    lim = base.limits
    peak_v = peak_w = 0.0
    for _ in range(20):
        base.dev.drive(*cmd)
        base.step(TICK)
        v, w = base.wheels()
        peak_v, peak_w = max(peak_v, abs(v)), max(peak_w, abs(w))
        assert within(v, lim.max_v) and within(w, lim.max_w), f"{base.name}: {cmd} -> wheels {(v, w)}, limits {lim}"
    assert peak_v > 0.3 * lim.max_v or peak_w > 0.3 * lim.max_w  # it was clipped, not refused


def test_stop_overtakes_a_drive_still_pending_in_the_same_tick(base) -> None:
    hold(base, 0.2, 0.0, 0.5)
    base.dev.drive(0.3, 0.5)  # queued, not yet on the far side
    base.dev.stop()
    base.step(TICK)
    assert stopped(base)
    base.step(5 * TICK)  # and nothing queued behind it starts the wheels again
    assert stopped(base)


def test_stop_goes_out_within_one_tick_while_the_reader_is_starved(base) -> None:
    hold(base, 0.2, 0.0, 0.5)
    base.dev.drive(0.3, 0.0)
    base.starve(0.03)  # the reader gets no CPU: the drive's bytes may still sit unread by anyone
    base.dev.stop()
    base.step(TICK)
    assert stopped(base)


def test_a_reader_failure_surfaces_from_the_next_call_naming_the_device(base) -> None:
    if not base.has_reader:
        pytest.skip(f"{base.name}: no reader of its own")
    failed = device_failed()
    hold(base, 0.2, 0.0, 0.3)
    base.break_reader()
    base.step(2 * TICK)
    with pytest.raises(failed, match=base.dev.name):
        base.dev.state()
    with pytest.raises(failed, match=base.dev.name):
        base.dev.drive(0.2, 0.0)
    base.dev.close()  # still closes cleanly


def test_a_reader_failure_stops_the_wheels_within_one_tick_of_the_next_call(base) -> None:
    """The loop calls state() every tick: that call raises, and the device itself stops the wheels."""
    if not base.has_reader:
        pytest.skip(f"{base.name}: no reader of its own")
    hold(base, 0.2, 0.0, 0.5)
    assert not stopped(base)
    base.break_reader()
    base.step(TICK)
    with pytest.raises(DeviceError):
        base.dev.state()  # the loop's next call; no stop() from anyone
    base.step(TICK)
    assert stopped(base), f"{base.name}: the reader died and the wheels run on at {base.wheels()}"


def test_after_a_reader_failure_the_loops_stop_still_reaches_the_wheels(base) -> None:
    """The loop's emergency stop on the failed call: stop() must still get out while the port works."""
    if not base.has_reader:
        pytest.skip(f"{base.name}: no reader of its own")
    hold(base, 0.2, 0.0, 0.5)
    base.break_reader()
    base.step(TICK)
    with pytest.raises(DeviceError):
        base.dev.state()
    base.dev.stop()
    base.step(TICK)
    assert stopped(base), f"{base.name}: stop() after a reader failure left the wheels at {base.wheels()}"


def _reported_within(h, seconds: float) -> float | None:
    """Drive every tick; the time after which a call first raised a DeviceError naming the device, or None."""
    t = 0.0
    while t < seconds + 1e-9:
        try:
            h.dev.state()
            h.dev.drive(0.2, 0.0)
        except DeviceError as exc:
            assert h.dev.name in str(exc) or getattr(getattr(h, "port", None), "url", "?") in str(exc), exc
            return t
        h.step(TICK)
        t += TICK
    return None


def test_a_pulled_cable_is_reported_within_the_base_timeout(base) -> None:
    hold(base, 0.2, 0.0, 0.5)
    base.pull_cable()
    t = _reported_within(base, BASE_TIMEOUT)
    assert t is not None, f"{base.name}: cable pulled {BASE_TIMEOUT} s ago and every call still succeeds"


def test_a_silent_line_is_raised_or_left_visibly_stale_within_the_base_timeout(base) -> None:
    """RS-232 pulled, port still there: the driver must not keep stamping old news as fresh."""
    hold(base, 0.2, 0.0, 0.5)
    base.cut_cable()
    t0 = base.now()
    hold_t = 0.0
    while hold_t < BASE_TIMEOUT + TICK:
        try:
            st = base.dev.state()
            base.dev.drive(0.2, 0.0)
        except DeviceError:
            return
        base.step(TICK)
        hold_t += TICK
    assert st.timestamp <= t0 + 1e-9, f"{base.name}: state stamped {st.timestamp:.2f} after the line went " \
                                      f"silent at {t0:.2f}"
