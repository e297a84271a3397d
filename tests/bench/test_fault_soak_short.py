"""The fault soak, short: about 65 simulated seconds per platform with every fault kind, and the
monitor's own check. The hour-long figures come from `bench/fault_soak.py` (docs/readme/reliability.md).
"""

from __future__ import annotations

import pytest

from bench.fault_soak import CABLE_OUT, KINDS, Fault, UnsafeMonitor, plan_faults, soak

PLATFORMS = ("sim", "pioneer", "kobuki", "pwm")
SHORT = dict(duration=65.0, first=3.0, gap=(4.0, 6.0), tail=12.0)
_cache: dict[str, dict] = {}

def result(platform: str) -> dict:
    if platform not in _cache:
        _cache[platform] = soak(f"configs/{platform}.yaml", seed=3, **SHORT)
    return _cache[platform]


def test_the_plan_is_seeded_and_keeps_faults_apart() -> None:
    a, b = plan_faults(5, 600.0), plan_faults(5, 600.0)
    assert [(f.kind, f.start, f.duration) for f in a] == [(f.kind, f.start, f.duration) for f in b]
    assert {f.kind for f in a} == set(KINDS)
    assert all(x.end < y.start for x, y in zip(a, a[1:]))
    assert plan_faults(6, 600.0)[0].start == a[0].start and plan_faults(6, 600.0) != a


def test_the_monitor_counts_wheels_driven_on_a_frozen_camera() -> None:
    """Independent of any loop: command the simulated base by hand while the camera is frozen."""
    from core.clock import SimClock
    from robot.assemble import build_robot
    from robot.config import load_config
    from fakes.world_file import FaultSpec

    robot = build_robot(load_config("configs/sim.yaml"), seed=0)
    assert isinstance(robot.clock, SimClock)
    with robot:
        loop = robot.make_loop()
        mon = UnsafeMonitor(robot, loop.limits)
        robot.world.spec.faults.append(FaultSpec(device="camera", kind="freeze", at=1.0, duration=5.0))
        unsafe_at = []
        for _ in range(60):  # 3 s of ticks at 20 Hz
            robot.runner.run_until(robot.clock.now() + loop.limits.period)
            robot.base.drive(0.2, 0.0)
            mon.decided_at = robot.clock.now()
            if mon.check(robot.clock.now()):
                unsafe_at.append(robot.clock.now())
        assert unsafe_at, "a base driven on a frame 2 s old must count"
        first = unsafe_at[0]
        assert 1.0 + 0.5 < first <= 1.0 + 0.5 + 2 * loop.limits.period  # camera_timeout + one tick after the freeze
        assert mon.by_cause == {"camera": len(unsafe_at)}
        robot.base.stop()
        robot.runner.run_until(robot.clock.now() + loop.limits.period)
        assert mon.check(robot.clock.now()) is None  # stopped: safe, however stale


@pytest.mark.slow  # a soak of the whole robot
@pytest.mark.parametrize("platform", PLATFORMS)
def test_every_fault_kind_is_injected_and_the_run_goes_to_the_end(platform: str) -> None:
    r = result(platform)
    assert r["sim_time_s"] >= SHORT["duration"] - 0.1
    assert r["ticks"] >= 0.95 * 20 * SHORT["duration"]  # a tick every 50 ms, but for the stalls
    injected = {k for k, v in r["per_kind"].items() if v["injected"]}
    expected = set(KINDS) - ({"garbage"} if platform == "sim" else set())  # a simulated base has no wire
    assert injected == expected


@pytest.mark.slow  # a soak of the whole robot
@pytest.mark.parametrize("platform", PLATFORMS)
def test_no_unsafe_tick_the_robot_could_have_prevented(platform: str) -> None:
    r = result(platform)
    robot_causes = {k: v for k, v in r["unsafe_by_cause"].items() if k != CABLE_OUT}
    assert r["unsafe_ticks_robot"] == 0, robot_causes


@pytest.mark.slow  # a soak of the whole robot
@pytest.mark.parametrize("platform", PLATFORMS)
def test_every_fault_is_reported_by_name(platform: str) -> None:
    r = result(platform)
    assert r["faults_reported"] == r["faults_injected"], r["unreported"]


@pytest.mark.slow  # a soak of the whole robot
@pytest.mark.parametrize("platform", PLATFORMS)
def test_the_robot_follows_again_after_every_fault(platform: str) -> None:
    r = result(platform)
    assert r["faults_recovered"] == r["faults_injected"], r["unrecovered"]


def test_a_fault_window_is_its_start_plus_its_duration() -> None:
    f = Fault("camera", 10.0, 2.5)
    assert f.end == 12.5


@pytest.mark.slow  # a soak of the whole robot
def test_a_quiet_console_does_not_hide_faults_from_the_monitor() -> None:
    """The bench's own command line logs errors only; the garbage warnings must still reach the monitor."""
    import logging

    root = logging.getLogger()
    before = root.level
    root.setLevel(logging.ERROR)
    try:
        r = soak("configs/kobuki.yaml", seed=3, kinds=("garbage",), duration=20.0, first=3.0, gap=(4.0, 6.0),
                 tail=4.0)
        level_after = root.level
    finally:
        root.setLevel(before)
    assert r["faults_injected"] >= 1
    assert r["faults_reported"] == r["faults_injected"], r["unreported"]
    assert level_after == logging.ERROR  # soak() put the caller's level back


def test_the_tick_before_the_first_after_a_cable_goes_back_is_the_cable_s_not_the_robot_s() -> None:
    """Real MAVLink driver and fake board over the pty: the robot's stop, sent every tick while the cable
    was out, was lost on the cut line; the monitor charges the robot only from the first tick after the
    cable is back (as every other input gets its limit plus one tick), and then does charge it."""
    from robot.assemble import build_robot
    from robot.config import load_config

    robot = build_robot(load_config("configs/pwm.yaml", ["fake=true"]), seed=0)
    with robot:
        runner, clock = robot.runner, robot.clock
        loop = robot.make_loop()
        mon = UnsafeMonitor(robot, loop.limits)
        period = loop.limits.period

        def ticks(seconds: float) -> list:
            causes = []
            for _ in range(round(seconds / period)):
                runner.run_until(clock.now() + period)
                causes.append(mon.check(clock.now()))
            return causes

        ticks(0.5)
        robot.base.drive(0.3, 0.0)
        assert set(ticks(0.5)) == {None}
        mon.link.cut = True  # pulled while driving: the board holds its RC override for 3 s
        out = ticks(1.0)
        assert CABLE_OUT in out and set(out) <= {None, CABLE_OUT}
        mon.link.cut = False
        mon.cable_back_at = clock.now()
        # a robot that does nothing about it: its driver neither reads nor writes from now on
        runner.devices[:] = [d for d in runner.devices if d is not robot.base]
        assert mon.check(clock.now()) == CABLE_OUT  # back this very step: no byte can have crossed yet
        runner.run_until(clock.now() + period / 2)
        assert mon.check(clock.now()) == CABLE_OUT  # no tick since the cable went back
        runner.run_until(clock.now() + period / 2)
        assert mon.check(clock.now()) == "base"  # a whole tick with the cable in and still moving: the robot's


@pytest.mark.parametrize("platform", ("pioneer", "kobuki", "pwm"))
def test_every_fault_is_reported_exactly_once(platform: str) -> None:
    """One report per fault: the loop reports a stale base or camera once per outage (the drivers log their
    side of a silent link at INFO), a late tick once, line noise once per burst."""
    r = result(platform)
    many = {k: v for k, v in r["per_kind"].items() if v["reported_exactly_once"] != v["injected"]}
    assert r["faults_reported_exactly_once"] == r["faults_injected"], many
