"""The simulation runner in lockstep and in real time, and the clock build_robot picks for a mix of real and fake."""

from __future__ import annotations

import io

import pytest

from core.clock import SimClock
from fakes.world import World
from fakes.world_file import load_world
from robot.assemble import build_robot
from robot.config import load_config
from robot.run import run
from robot.sim import SimRunner, WallClock, wait_on
from tests.robot.bench_rig import CONFIGS, REPO, TcpFake


class RecordingWorld(World):
    """The real world, also noting each dt it was stepped by."""

    def __init__(self) -> None:
        super().__init__(load_world(REPO / "worlds" / "default.yaml"))
        self.dts: list[float] = []

    def step(self, dt: float) -> None:
        self.dts.append(dt)
        super().step(dt)


def test_lockstep_steps_exactly_one_step_of_simulated_time() -> None:
    clock, world = SimClock(), RecordingWorld()
    runner = SimRunner(clock, world, 0.01)
    assert not runner.realtime
    assert runner.run_until(0.1) == pytest.approx(0.1)
    assert world.dts == [0.01] * 10 and world.time == pytest.approx(clock.now())


class _ScriptedWallTime:
    """A monotonic clock whose sleeps take exactly as long as asked, plus a fixed scheduling lag.

    The pacing logic is tested against it, so machine load cannot make the test fail.
    """

    def __init__(self, lag: float = 0.0005) -> None:
        self.t = 100.0
        self.lag = lag
        self.sleeps: list[float] = []

    def monotonic(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        self.sleeps.append(dt)
        self.t += dt + self.lag


def test_real_time_steps_follow_the_wall_clock() -> None:
    wall = _ScriptedWallTime()
    clock, world = WallClock(wall.monotonic, wall.sleep), RecordingWorld()
    runner = SimRunner(clock, world, 0.01)
    assert runner.realtime and not clock.simulated
    runner.step()  # the first step brings the world level with the clock, which started before it
    world.dts.clear()
    t0 = clock.now()
    now = runner.run_until(t0 + 0.1)
    assert now >= t0 + 0.1 - 1e-6
    assert 9 <= len(world.dts) <= 11  # paced: one step per 10 ms of wall time, not as fast as the CPU can
    assert all(0.01 - 1e-4 <= dt <= 0.015 for dt in world.dts[1:])
    assert world.time == pytest.approx(clock.now(), abs=0.011)  # the world's time is the clock's time


def test_real_time_catches_up_after_a_long_call_in_slices() -> None:
    """A blocking handshake in another device must not make the kinematics take one coarse jump."""
    clock, world = WallClock(), RecordingWorld()
    runner = SimRunner(clock, world, 0.01)
    runner.step()
    clock._t0 -= 0.2  # 0.2 s went by in a call that did not step the runner
    world.dts.clear()
    runner.step()
    assert sum(world.dts) == pytest.approx(0.2, abs=0.02)
    assert max(world.dts) <= 0.015 and len(world.dts) >= 15


def test_wait_on_returns_when_the_condition_holds_or_the_time_is_up() -> None:
    clock = SimClock()
    runner = SimRunner(clock, RecordingWorld(), 0.005)
    assert wait_on(clock, runner, 1.0, lambda: clock.now() >= 0.3)
    assert clock.now() == pytest.approx(0.3, abs=0.03)
    assert not wait_on(clock, runner, 0.2, lambda: False)
    assert clock.now() == pytest.approx(0.5, abs=0.03)
    assert wait_on(clock, runner, 0.333)  # no condition: just let the time pass (must not spin on float dust)
    assert clock.now() == pytest.approx(0.833, abs=0.006)


def test_build_robot_picks_lockstep_for_all_fakes_and_real_time_for_a_mix() -> None:
    all_fake = build_robot(load_config(CONFIGS["pioneer"], ["fake=true"]))
    try:
        assert all_fake.clock.simulated and not all_fake.runner.realtime
    finally:
        all_fake.close()
    mixed = build_robot(load_config(CONFIGS["pioneer"], ["camera.fake=true", "pantilt.fake=true"]))
    try:
        assert not mixed.clock.simulated and mixed.runner.realtime and mixed.runner.clock is mixed.clock
    finally:
        mixed.close()


@pytest.mark.slow  # a whole run in real time
def test_robot_run_of_a_mixed_config_ticks_in_real_time() -> None:
    """`robot run` with a real base (the TCP fake, as MobileSim) and a simulated camera and head."""
    with TcpFake(subclass="p2dx") as fake:
        cfg = load_config(CONFIGS["pioneer"], [f"base.port={fake.address}", "camera.fake=true", "pantilt.fake=true"])
        code, summary = run(cfg, duration=1.0, out=io.StringIO(), status=False)
    assert code == 0, summary
    assert summary["time_factor"] == pytest.approx(1.0, abs=0.35)  # real time, not as fast as possible
    assert 15 <= summary["ticks"] <= 22  # 20 Hz for 1 s
    assert summary["frames_processed"] >= 5
