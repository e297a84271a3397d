"""Stop-first on every path a stale command could take (issue 9, part 1).

Each test drives the simulated robot (sim base, rendered camera, lockstep
SimClock) to a moment where the behaviour commands real motion, then breaks
one thing and looks at what the world's body was last commanded. A "stall"
is modelled the way it happens on a robot: the world and its devices go on
(`runner.step()`) while the tick is stuck.
"""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from core.errors import SafetyStop, StopReason
from robot.config import load_config
from robot.loop import StallWatchdog
from tests.robot.test_loop import REPO, _robot, _run


def _moving(robot) -> bool:
    body = robot.world.body
    return abs(body.cmd_v) > 0.05 or abs(body.cmd_w) > 0.05


def _stopped(robot) -> bool:
    return robot.world.body.cmd_v == 0.0 and robot.world.body.cmd_w == 0.0


def _tick_once(robot, loop):
    """One loop period of world and devices, then one tick."""
    _stall(robot, loop.limits.period - robot.runner.step_s)
    return loop.tick(robot.runner.step())


def _stall(robot, seconds: float) -> None:
    """The tick is stuck while the world and its devices go on for `seconds` of simulated time."""
    end = robot.clock.now() + seconds
    while robot.clock.now() < end - 1e-9:
        robot.runner.step()


def _slow_frames(robot, loop, left: int = 0) -> dict[str, int]:
    """Make the next `left` frames' perception take 1.5 periods (simulated); set `["left"]` again for more."""
    real = loop.perception.process
    slow = {"left": left}

    def maybe_slow(*a, **k):
        if slow["left"]:
            slow["left"] -= 1
            _stall(robot, 1.5 * loop.limits.period)
        return real(*a, **k)

    loop.perception.process = maybe_slow  # type: ignore[method-assign]
    return slow


# -- observers inside the guard ----------------------------------------------------------------------


def test_an_observer_that_raises_stops_the_base_before_its_error_propagates(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        events: list[str] = []
        armed = {"on": False}

        def flaky_recorder(rec) -> None:
            if armed["on"] and _moving(robot):
                events.append("observer raised")
                raise OSError("disk full")

        loop = robot.make_loop([flaky_recorder])
        _run(robot, loop, 1.5)
        assert _moving(robot), "the robot should be following by now"
        real_stop = robot.base.stop

        def noted_stop() -> None:
            events.append("stop")
            real_stop()

        robot.base.stop = noted_stop  # type: ignore[method-assign]
        armed["on"] = True
        with pytest.raises(OSError, match="disk full"):
            _tick_once(robot, loop)
        events.append("error seen by the caller")
        assert _stopped(robot)
        assert events == ["observer raised", "stop", "error seen by the caller"]
        assert loop.stats.stop_codes == [StopReason.OBSERVER]
        assert "disk full" in loop.stats.stop_reasons[0]


# -- base state read after perception, fresh when the command goes out ---------------------------------


def test_base_state_is_read_after_perception(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        calls: list[str] = []
        loop = robot.make_loop()
        real_process, real_state = loop.perception.process, robot.base.state

        def process(*a, **k):
            calls.append("perception")
            return real_process(*a, **k)

        def state():
            calls.append("state")
            return real_state()

        loop.perception.process = process  # type: ignore[method-assign]
        robot.base.state = state  # type: ignore[method-assign]
        _run(robot, loop, 1.0)
        assert loop.stats.frames_processed > 10
        pairs = [calls[i:i + 2] for i, c in enumerate(calls) if c == "perception"]
        assert pairs and all(p == ["perception", "state"] for p in pairs)


def test_a_base_that_goes_silent_during_a_slow_frame_is_caught_before_drive(tmp_path: Path) -> None:
    # 2.6 m from the ball: still closing in at 3.5 s (from 1.8 m it is slowing to its stop distance by then, and
    # whether it is still above _moving's threshold came down to the camera noise's draw)
    robot = _robot(tmp_path, {"faults": [{"device": "base", "kind": "freeze", "at": 3.55}],
                              "robot": {"x": 1.2, "y": 3.0, "theta": 0.0}})
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 3.5)  # past loop.startup_grace
        assert _moving(robot)
        real = loop.perception.process
        base_timeout = loop.limits.base_timeout

        def slow(*a, **k):  # the frame takes longer than the base timeout; the base goes silent meanwhile
            _stall(robot, base_timeout + 0.2)
            return real(*a, **k)

        loop.perception.process = slow  # type: ignore[method-assign]
        drives: list[tuple[float, float]] = []
        real_drive = robot.base.drive
        robot.base.drive = lambda v, w: (drives.append((v, w)), real_drive(v, w))  # type: ignore[method-assign]
        with pytest.raises(SafetyStop, match="no report") as err:
            _tick_once(robot, loop)
        assert err.value.reason is StopReason.BASE_STALE
        assert drives == [] and _stopped(robot)


# -- the halted latch ------------------------------------------------------------------------------------


def test_a_stalled_tick_that_resumes_does_not_undo_the_watchdog_stop(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        records = []
        loop = robot.make_loop([records.append])
        _run(robot, loop, 1.5)
        assert _moving(robot)
        fired = threading.Event()
        real_stop = robot.base.stop

        def stop_and_note() -> None:
            real_stop()
            fired.set()

        robot.base.stop = stop_and_note  # type: ignore[method-assign]
        real = loop.perception.process
        dog = StallWatchdog(loop, timeout=0.05)

        def stuck(*a, **k):  # blocked in perception until the watchdog has stopped the base
            dog.start()
            assert fired.wait(5.0), "watchdog did not fire"
            return real(*a, **k)

        loop.perception.process = stuck  # type: ignore[method-assign]
        try:
            rec = _tick_once(robot, loop)
        finally:
            dog.stop()
            loop.perception.process = real  # type: ignore[method-assign]
        assert abs(rec.command.v) > 0.05, "the stuck tick had decided to move"
        assert _stopped(robot), "the stuck tick undid the watchdog's stop"
        assert rec.held is StopReason.STALL
        assert loop.stats.stop_codes == [StopReason.STALL]
        # the next ticks move again once a frame and a base report newer than the stop are in
        held = 0
        for _ in range(10):
            rec = _tick_once(robot, loop)
            if rec.held is None:
                break
            held += 1
            assert _stopped(robot)
        assert rec.held is None and not loop.halted and _moving(robot)
        assert held <= 1  # 30 fps camera, 20 Hz loop: a new frame by the next tick or the one after


def test_the_latch_needs_both_a_new_frame_and_a_new_base_report(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.5)
        assert _moving(robot)
        old_frame, old_state = robot.camera.latest(), robot.base.state()
        real_latest, real_state = robot.camera.latest, robot.base.state
        loop.emergency_stop(StopReason.STALL)
        assert _stopped(robot)
        # a base report newer than the stop, but the camera has nothing new: still halted
        robot.camera.latest = lambda: old_frame  # type: ignore[method-assign]
        for _ in range(3):
            rec = _tick_once(robot, loop)
            assert _stopped(robot) and rec.held is StopReason.STALL
        # new frames, but the base reports nothing newer than the stop: still halted
        robot.camera.latest = real_latest  # type: ignore[method-assign]
        robot.base.state = lambda: old_state  # type: ignore[method-assign]
        for _ in range(3):
            rec = _tick_once(robot, loop)
            assert _stopped(robot) and rec.held is StopReason.STALL
        assert loop.halted
        robot.base.state = real_state  # type: ignore[method-assign]
        rec = _tick_once(robot, loop)
        assert rec.held is None and _moving(robot)
        assert loop.stats.withheld == 6


# -- overrun policy --------------------------------------------------------------------------------------


def test_the_shipped_configs_stop_after_three_overruns_in_a_row() -> None:
    for name in ("sim", "pioneer", "kobuki", "pwm"):
        assert load_config(REPO / "configs" / f"{name}.yaml").loop.overrun_limit == 3, name


def test_an_overrunning_tick_sends_stop_instead_of_its_late_command(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.5)
        assert _moving(robot)
        _slow_frames(robot, loop, 1)
        rec = _tick_once(robot, loop)
        assert abs(rec.command.v) > 0.05 and rec.overrun
        assert _stopped(robot), "the late command was sent"
        assert rec.held is StopReason.OVERRUN
        assert loop.stats.stop_codes == []  # one late tick is not an emergency: no latch
        rec = _tick_once(robot, loop)
        assert rec.held is None and not rec.overrun and _moving(robot)
        assert loop.stats.overruns == 1 and loop.stats.consecutive_overruns == 0


def test_three_overruns_in_a_row_stop_the_run_by_default(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.5)
        _slow_frames(robot, loop, 10**6)  # every frame
        ticks0 = loop.stats.ticks
        with pytest.raises(SafetyStop, match="in a row") as err:
            for _ in range(10):
                _tick_once(robot, loop)
        assert err.value.reason is StopReason.OVERRUN
        assert loop.stats.ticks - ticks0 == 3 and loop.stats.withheld == 3
        assert loop.stats.stop_codes == [StopReason.OVERRUN] and _stopped(robot) and loop.halted


def test_lockstep_ticks_that_are_slow_on_the_wall_clock_are_not_overruns(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        wall = {"t": 0.0}

        def slow_wall() -> float:  # every reading 1.5 periods later: a loaded CPU, but no simulated time passes
            wall["t"] += 1.5 * loop.limits.period
            return wall["t"]

        loop._perf = slow_wall
        _run(robot, loop, 2.0)
        assert loop.stats.ticks >= 39 and loop.stats.overruns == 0 and loop.stats.stop_codes == []
        assert loop.stats.worst_compute_s >= loop.limits.period  # still reported as compute time


# -- reason codes ------------------------------------------------------------------------------------------


def test_safety_stops_carry_a_code_and_the_summary_reports_it(tmp_path: Path) -> None:
    from robot.run import run
    from tests.robot.test_loop import _world

    world = _world(tmp_path, faults=[{"device": "camera", "kind": "freeze", "at": 1.0}])
    cfg = load_config(REPO / "configs/sim.yaml")
    code, s = run(cfg, str(world), duration=3.0, out=open("/dev/null", "w"), status=False)
    assert code == 3 and s["exit_reason"] == "camera-stale"
    assert s["emergency_stops"][0]["code"] == StopReason.CAMERA_STALE.value
    assert s["emergency_stops"][0]["reason"] == StopReason.CAMERA_STALE.label


def test_a_non_finite_command_is_never_sent_and_is_coded(tmp_path: Path) -> None:
    from behaviours.types import Command
    from robot.loop import NonFiniteCommand

    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.5)
        assert _moving(robot)
        loop.behaviour.step = lambda *a, **k: Command(v=float("nan"), w=0.0)  # type: ignore[method-assign]
        with pytest.raises(NonFiniteCommand):
            _tick_once(robot, loop)
        assert _stopped(robot) and loop.stats.stop_codes == [StopReason.NON_FINITE]
