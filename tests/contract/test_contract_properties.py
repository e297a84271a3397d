"""Property tests over random command sequences, for every `DriveBase` and `PanTilt` (issue 9 part 6).

Commands include NaN, infinities and huge values; sequences include closes and faults (the device's
reader failing, its cable pulled). Measured on the FAR side, after every step: the wheels (head rates)
never exceed the device's limits, and within one tick of any fault the wheels are stopped and stay so
(for a reader failure: one tick after the loop's next call, which raises it, as a loop calls
state()/position() every tick).
A pulled cable is the one fault whose stop cannot reach the far side (the firmware's own watchdog is
all there is); there only the limits are asserted.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import DeviceError
from harness import DRIVE_HARNESSES, HEAD_HARNESSES, TICK

STILL = 1e-3

values = st.one_of(
    st.floats(min_value=-3.0, max_value=3.0),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e9, -1e9, 1.7976931348623157e308, 0.0]),
)
_drive_common = (
    st.tuples(st.just("drive"), values, values),
    st.tuples(st.just("step"), st.integers(1, 6)),
    st.tuples(st.just("stop")),
    st.tuples(st.just("close")),
    st.tuples(st.just("cable")),
)
drive_ops = st.one_of(*_drive_common)
drive_ops_with_reader_faults = st.one_of(*_drive_common, st.tuples(st.just("reader")))
SETTINGS = settings(max_examples=15, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def within(value: float, limit: float) -> bool:
    return abs(value) <= limit * 1.02 + 0.01


def _loop_call(h, read) -> None:
    """What the loop does every tick: read the device (a recorded reader failure raises here)."""
    try:
        read()
    except (DeviceError, ValueError):
        pass


def _run_drive(h, ops) -> None:
    lim = h.limits
    halted = False  # a close happened: the wheels must be stopped from the next tick on
    failing = 0  # ticks since a reader fault: stopped from the tick after the loop's next call saw it
    unreachable = False  # cable pulled: only the firmware can stop
    for op in ops:
        kind = op[0]
        must_stop = False
        if kind == "drive":
            _, v, w = op
            try:
                h.dev.drive(v, w)
            except (DeviceError, ValueError):
                pass  # after a fault or close the device refuses; the wheels are checked below
            must_stop = not (math.isfinite(v) and math.isfinite(w))
        elif kind == "stop":
            h.dev.stop()
            must_stop = True
        elif kind == "close":
            h.dev.close()
            halted = True
        elif kind == "reader":
            if not h.has_reader:
                continue
            h.break_reader()
            failing = failing or 1
        elif kind == "cable":
            h.pull_cable()
            unreachable = True
        n = op[1] if kind == "step" else 1
        for _ in range(n):
            h.step(TICK)
            v, w = h.wheels()
            assert within(v, lim.max_v) and within(w, lim.max_w), \
                f"{h.name}: wheels at {(v, w)} beyond {lim} after {op}"
            if failing:
                failing += 1
            if (halted or must_stop or failing > 2) and not unreachable:
                assert abs(v) <= STILL and abs(w) <= STILL, f"{h.name}: wheels at {(v, w)} one tick after {op}"
            must_stop = False
            if not h.dev.closed:
                _loop_call(h, h.dev.state)


def _drive_property(name: str, ops_strategy) -> None:
    @SETTINGS
    @given(st.lists(ops_strategy, min_size=1, max_size=12))
    def run(ops) -> None:
        h = DRIVE_HARNESSES[name]().open()
        try:
            h.step(0.2)
            _run_drive(h, [("drive", 0.3, 0.5)] + ops)  # so every fault finds the wheels moving
        finally:
            h.close()

    run()


@pytest.mark.parametrize("name", sorted(DRIVE_HARNESSES))
def test_random_command_sequences_keep_the_wheels_inside_the_limits_and_stop_on_closes(name) -> None:
    _drive_property(name, drive_ops)


@pytest.mark.parametrize("name", sorted(DRIVE_HARNESSES))
def test_random_sequences_with_reader_failures_stop_the_wheels_within_one_tick(name) -> None:
    _drive_property(name, drive_ops_with_reader_faults)


_head_common = (
    st.tuples(st.just("rate"), values, values),
    st.tuples(st.just("move"), values, values),
    st.tuples(st.just("step"), st.integers(1, 6)),
    st.tuples(st.just("stop")),
    st.tuples(st.just("close")),
)
head_ops = st.one_of(*_head_common)
head_ops_with_reader_faults = st.one_of(*_head_common, st.tuples(st.just("reader")))


def _run_head(h, ops) -> None:
    lim = h.limits
    halted = False
    failing = 0
    for op in ops:
        kind = op[0]
        must_stop = False
        if kind in ("rate", "move"):
            _, a, b = op
            try:
                (h.dev.move_rate if kind == "rate" else h.dev.move_to)(a, b)
            except (DeviceError, ValueError):
                pass
            must_stop = not (math.isfinite(a) and math.isfinite(b))
        elif kind == "stop":
            h.dev.stop()
            must_stop = True
        elif kind == "close":
            h.dev.close()
            halted = True
        elif kind == "reader":
            if not h.has_reader:
                continue
            h.break_reader()
            failing = failing or 1
        n = op[1] if kind == "step" else 1
        for _ in range(n):
            h.step(TICK)  # the far side reads what was sent, and the head settles into it
            pr, tr = h.rates(TICK)
            pan, tilt = h.angles()
            assert within(pr, lim.max_pan_rate) and within(tr, lim.max_tilt_rate), \
                f"{h.name}: head at {(pr, tr)} rad/s beyond {lim} after {op}"
            assert lim.pan_min - 0.01 <= pan <= lim.pan_max + 0.01, f"{h.name}: pan {pan} after {op}"
            assert lim.tilt_min - 0.01 <= tilt <= lim.tilt_max + 0.01, f"{h.name}: tilt {tilt} after {op}"
            if failing:
                failing += 1
            if halted or must_stop or failing > 2:
                assert not h.moving(), f"{h.name}: head still moving two ticks after {op}"
            must_stop = False
            if not h.dev.closed:
                _loop_call(h, h.dev.position)


def _head_property(name: str, ops_strategy) -> None:
    @SETTINGS
    @given(st.lists(ops_strategy, min_size=1, max_size=10))
    def run(ops) -> None:
        h = HEAD_HARNESSES[name]().open()
        try:
            h.step(0.2)
            _run_head(h, [("rate", 0.3, 0.2)] + ops)  # so every fault finds the head moving
        finally:
            h.close()

    run()


@pytest.mark.parametrize("name", sorted(HEAD_HARNESSES))
def test_random_head_sequences_stay_inside_the_limits_and_stop_on_closes(name) -> None:
    _head_property(name, head_ops)


@pytest.mark.parametrize("name", sorted(HEAD_HARNESSES))
def test_random_head_sequences_with_reader_failures_stop_the_head(name) -> None:
    _head_property(name, head_ops_with_reader_faults)
