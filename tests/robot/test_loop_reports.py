"""One report per fault from the loop (issue 9, the fault soak's "reported once by name").

The loop is the one place that decides a camera or base has gone stale: the
first stale tick stops and raises `SafetyStop` naming the device, later ticks
while it stays stale stop and hold without raising, and its return is logged
once at INFO. A late tick is logged once per run of late ticks, and not at all
when the stall watchdog has already reported (and stopped) that stall. Ticks
that stop on a stale input still count as ticks for the stall watchdog.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

import pytest

from behaviours.types import STOP
from core.errors import DeviceError, SafetyStop, StopReason
from robot.loop import StallWatchdog
from tests.robot.test_loop import _robot, _run
from tests.robot.test_loop_safety import _moving, _slow_frames, _stall, _stopped, _tick_once


def _supervise(robot, loop, seconds: float, carry_on: type[Exception] = SafetyStop
               ) -> tuple[list[Exception], list, list[bool]]:
    """Tick for `seconds` as the fault soak's supervisor does: carry on after a SafetyStop (or any `carry_on`)."""
    period = loop.limits.period
    end = robot.clock.now() + seconds
    next_tick = robot.clock.now()
    stops, records = [], []
    moving = []
    while robot.clock.now() < end:
        now = robot.runner.step()
        if now >= next_tick - 1e-9:
            try:
                records.append(loop.tick(now))
            except carry_on as exc:
                stops.append(exc)
                records.append(None)
            assert not (loop.halted and _moving(robot)), f"moving while halted at {now:.3f} s"
            moving.append(_moving(robot))
            next_tick += period
    return stops, records, moving


@pytest.mark.parametrize("device,reason,back", [("base", StopReason.BASE_STALE, "reporting again"),
                                                ("camera", StopReason.CAMERA_STALE, "new frames again")])
def test_a_stale_input_is_reported_once_and_its_return_once(tmp_path: Path, caplog, device, reason, back) -> None:
    robot = _robot(tmp_path, {"faults": [{"device": device, "kind": "freeze", "at": 6.0, "duration": 2.0}]})
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 5.9)
        assert _moving(robot)
        with caplog.at_level(logging.INFO, logger="robot.loop"):
            stops, records, _ = _supervise(robot, loop, 2.5)  # the 2 s freeze and 0.4 s after it
        assert [s.reason for s in stops] == [reason], "one SafetyStop for the whole outage"
        first = records.index(None)
        frozen = [r for r in records[first + 1:] if r is not None and r.now < 8.0]
        assert len(frozen) > 20 and all(r.held is reason for r in frozen)  # stopped and held, quietly
        assert loop.stats.stop_codes == [reason]
        backs = [r.getMessage() for r in caplog.records if back in r.getMessage()]
        name = robot.base.name if device == "base" else robot.camera.name
        assert len(backs) == 1 and name in backs[0], backs
        assert all(r.levelno < logging.WARNING for r in caplog.records if r.name == "robot.loop")
        stops, records, moving = _supervise(robot, loop, 1.5)
        assert stops == [] and not loop.halted and records[-1].held is None
        assert any(moving)  # driving again


def test_a_base_that_reported_and_then_went_silent_is_stopped_at_base_timeout_even_in_the_startup_grace(
        tmp_path: Path) -> None:
    """The grace is for a base that has not reported yet, not for one that stopped reporting."""
    robot = _robot(tmp_path, {"faults": [{"device": "base", "kind": "freeze", "at": 1.0}]})
    with robot:
        loop = robot.make_loop()
        assert loop.limits.startup_grace > 1.0 + loop.limits.base_timeout + 2 * loop.limits.period
        with pytest.raises(SafetyStop, match="no report") as err:
            _run(robot, loop, 3.5)
        assert err.value.reason is StopReason.BASE_STALE
        assert robot.clock.now() <= 1.0 + loop.limits.base_timeout + 2 * loop.limits.period
        assert _stopped(robot)


def test_a_tick_that_stops_on_a_stale_input_still_counts_for_the_stall_watchdog(tmp_path: Path) -> None:
    robot = _robot(tmp_path, {"faults": [{"device": "base", "kind": "freeze", "at": 3.55}]})
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 3.5)
        with pytest.raises(SafetyStop):
            for _ in range(40):
                before = loop.last_tick_wall
                _tick_once(robot, loop)
                assert loop.last_tick_wall > before
        assert loop.last_tick_wall > before, "a tick that raised left the watchdog thinking the loop was stuck"
        before = loop.last_tick_wall
        rec = _tick_once(robot, loop)  # still silent: held, and a tick
        assert rec.held is StopReason.BASE_STALE and loop.last_tick_wall > before


def test_a_late_tick_is_logged_once_per_run_of_late_ticks(tmp_path: Path, caplog) -> None:
    robot = _robot(tmp_path, overrides=["loop.overrun_limit=0"])
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.5)
        slow = _slow_frames(robot, loop)
        with caplog.at_level(logging.WARNING, logger="robot.loop"):
            slow["left"] = 3
            for _ in range(6):
                _tick_once(robot, loop)
            assert loop.stats.overruns == 3
            assert sum("overran" in r.getMessage() for r in caplog.records) == 1
            slow["left"] = 1  # a new run of late ticks: a new report
            for _ in range(3):
                _tick_once(robot, loop)
            assert sum("overran" in r.getMessage() for r in caplog.records) == 2


def test_a_stall_the_watchdog_reported_is_not_reported_again_by_the_late_tick(tmp_path: Path, caplog) -> None:
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.5)
        fired = threading.Event()
        real_stop = robot.base.stop

        def stop_and_note() -> None:
            real_stop()
            fired.set()

        robot.base.stop = stop_and_note  # type: ignore[method-assign]
        real = loop.perception.process
        dog = StallWatchdog(loop, timeout=0.05)

        def stuck(*a, **k):  # blocked (in simulated time too) until the watchdog has stopped the base
            _stall(robot, 2 * loop.limits.period)
            dog.start()
            assert fired.wait(5.0), "watchdog did not fire"
            return real(*a, **k)

        loop.perception.process = stuck  # type: ignore[method-assign]
        with caplog.at_level(logging.WARNING, logger="robot.loop"):
            try:
                rec = _tick_once(robot, loop)
            finally:
                dog.stop()
                loop.perception.process = real  # type: ignore[method-assign]
        assert rec.overrun and _stopped(robot)
        reports = [r.getMessage() for r in caplog.records]
        assert len(reports) == 1 and "stalled" in reports[0], reports


@pytest.mark.parametrize("device", ["base", "camera"])
def test_a_device_that_keeps_failing_is_reported_once_held_stopped_and_its_return_logged_once(
        tmp_path: Path, caplog, device) -> None:
    """A device raising the same error every call (the simulated base's `error` fault) is one fault, not 40."""
    robot = _robot(tmp_path, {"faults": [{"device": device, "kind": "error", "at": 6.0, "duration": 2.0}]})
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 5.9)
        assert _moving(robot)
        with caplog.at_level(logging.INFO, logger="robot.loop"):
            errors, records, _ = _supervise(robot, loop, 2.5, Exception)
        assert len(errors) == 1 and isinstance(errors[0], DeviceError), errors
        first = records.index(None)
        failing = [r for r in records[first + 1:] if r is not None and r.now < 8.0]
        assert len(failing) > 20 and all(r.held is StopReason.EXCEPTION and r.command == STOP for r in failing)
        assert loop.stats.stop_codes == [StopReason.EXCEPTION]
        backs = [r.getMessage() for r in caplog.records if "ran through again" in r.getMessage()]
        assert len(backs) == 1 and "DeviceError" in backs[0], backs
        assert all(r.levelno < logging.WARNING for r in caplog.records if r.name == "robot.loop")
        errors, records, _ = _supervise(robot, loop, 1.5, Exception)
        assert errors == [] and not loop.halted and records[-1].held is None
        assert _moving(robot)  # following again


def test_a_second_failure_after_the_device_came_back_is_a_new_report(tmp_path: Path) -> None:
    robot = _robot(tmp_path, {"faults": [{"device": "base", "kind": "error", "at": 6.0, "duration": 1.0},
                                         {"device": "base", "kind": "error", "at": 9.0, "duration": 1.0}]})
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 5.9)
        errors, _, _ = _supervise(robot, loop, 5.0, Exception)
        assert len(errors) == 2, errors
        assert loop.stats.stop_codes == [StopReason.EXCEPTION, StopReason.EXCEPTION]


def test_a_different_error_while_one_is_held_is_raised(tmp_path: Path) -> None:
    """Holding is for the same fault only: a new kind of failure is reported although the first still holds."""
    robot = _robot(tmp_path, {"faults": [{"device": "base", "kind": "error", "at": 6.0, "duration": 2.0},
                                         {"device": "camera", "kind": "error", "at": 7.0, "duration": 0.5}]})
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 5.9)
        errors, _, _ = _supervise(robot, loop, 1.5, Exception)
        texts = [str(e) for e in errors]
        assert len(errors) >= 2 and any("base" in t for t in texts) and any("camera" in t for t in texts), texts
