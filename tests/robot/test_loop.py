"""The loop's safety: stop first on an exception, a stale camera, a silent base, overruns and stalls."""

from __future__ import annotations

import math
import threading
from pathlib import Path

import pytest
import yaml

from core.errors import SafetyStop
from robot.assemble import build_robot
from robot.config import load_config

REPO = Path(__file__).resolve().parents[2]


def _world(tmp_path: Path, **extra) -> Path:
    data = yaml.safe_load((REPO / "worlds/default.yaml").read_text())
    data.update(extra)
    p = tmp_path / "world.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _robot(tmp_path: Path, world_extra: dict | None = None, overrides: list[str] = ()):
    cfg = load_config(REPO / "configs/sim.yaml", list(overrides))
    return build_robot(cfg, _world(tmp_path, **(world_extra or {})))


def _run(robot, loop, seconds: float) -> None:
    period = loop.limits.period
    end = robot.clock.now() + seconds
    next_tick = robot.clock.now()
    while robot.clock.now() < end:
        now = robot.runner.step()
        if now >= next_tick - 1e-9:
            loop.tick(now)
            next_tick += period


class Boom(RuntimeError):
    pass


def test_exception_in_perception_stops_the_base_first(tmp_path: Path) -> None:
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 3.0)
        robot.base.drive(0.3, 0.0)
        assert robot.world.body.cmd_v == pytest.approx(0.3)
        frames = {"n": 0}
        real = robot.perception.process

        def failing(*a, **k):
            frames["n"] += 1
            raise Boom("perception blew up")

        loop.perception.process = failing  # type: ignore[method-assign]
        with pytest.raises(Boom):
            _run(robot, loop, 1.0)
        assert frames["n"] == 1
        assert robot.world.body.cmd_v == 0.0 and robot.world.body.cmd_w == 0.0
        assert any("perception blew up" in r for r in loop.stats.stop_reasons)
        loop.perception.process = real  # type: ignore[method-assign]


def test_stale_camera_stops_within_timeout(tmp_path: Path) -> None:
    robot = _robot(tmp_path, {"faults": [{"device": "camera", "kind": "freeze", "at": 5.0}]})
    with robot:
        loop = robot.make_loop()
        with pytest.raises(SafetyStop, match="no new frame"):
            _run(robot, loop, 10.0)
        t = robot.clock.now()
        lim = loop.limits
        last = robot.camera.latest().timestamp  # the frozen camera's newest capture, on the loop's clock
        assert 5.0 - 1 / 30 - 1e-9 <= last <= 5.0 + 1e-9
        # the stop comes on the first tick past the newest frame's age limit: not a tick later
        assert last + lim.camera_timeout < t <= last + lim.camera_timeout + lim.period + 1e-9
        assert t <= 5.0 + lim.camera_timeout + 2 * lim.period + 1 / 30
        assert robot.world.body.cmd_v == 0.0 and robot.world.body.cmd_w == 0.0
        assert "camera stale" in loop.stats.stop_reasons


def test_silent_base_stops(tmp_path: Path) -> None:
    robot = _robot(tmp_path, {"faults": [{"device": "base", "kind": "freeze", "at": 5.0}]})
    with robot:
        loop = robot.make_loop()
        with pytest.raises(SafetyStop, match="no report"):
            _run(robot, loop, 10.0)
        assert robot.clock.now() <= 5.0 + loop.limits.base_timeout + 2 * loop.limits.period
        assert robot.world.body.cmd_v == 0.0
        assert "base stale" in loop.stats.stop_reasons


def test_overrun_limit_zero_only_counts_but_still_holds_late_commands(tmp_path: Path) -> None:
    robot = _robot(tmp_path, overrides=["loop.overrun_limit=0"])
    with robot:
        loop = robot.make_loop()
        real = loop.perception.process

        def slow(*a, **k):  # every frame takes 1.5 periods of simulated time while the world goes on
            end = robot.clock.now() + 1.5 * loop.limits.period
            while robot.clock.now() < end - 1e-9:
                robot.runner.step()
            return real(*a, **k)

        loop.perception.process = slow  # type: ignore[method-assign]
        _run(robot, loop, 2.0)
        assert loop.stats.overruns == loop.stats.ticks >= 10
        assert loop.stats.withheld == loop.stats.ticks and loop.stats.stop_codes == []
        assert robot.world.body.cmd_v == 0.0


def test_stall_watchdog_stops_a_stuck_loop(tmp_path: Path) -> None:
    from robot.loop import StallWatchdog

    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 1.0)
        robot.base.drive(0.2, 0.0)
        stopped = threading.Event()
        loop.observers.append(lambda rec: None)
        real_stop = robot.base.stop

        def stop_and_note() -> None:
            real_stop()
            stopped.set()

        robot.base.stop = stop_and_note  # type: ignore[method-assign]
        loop.last_tick_wall -= 10.0  # the loop has not ticked for 10 s
        dog = StallWatchdog(loop, timeout=0.05).start()
        try:
            assert stopped.wait(2.0), "watchdog did not stop the base"
        finally:
            dog.stop()
        assert dog.fired == 1 and robot.world.body.cmd_v == 0.0


def test_each_frame_is_processed_once(tmp_path: Path) -> None:
    robot = _robot(tmp_path, overrides=["loop.rate=100", "sim.step=0.005"])
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 2.0)
        # 30 fps camera, 100 Hz loop: about 60 frames in 2 s, about 200 ticks
        assert 55 <= loop.stats.frames_processed <= 62
        assert loop.stats.ticks >= 195


def _trajectory(tmp_path: Path, seed: int) -> list[tuple[float, float, float]]:
    cfg = load_config(REPO / "configs/sim.yaml", [f"sim.seed={seed}"])
    robot = build_robot(cfg, _world(tmp_path))
    out = []
    with robot:
        loop = robot.make_loop([lambda rec: out.append((robot.world.body.x, robot.world.body.y, robot.world.body.theta))])
        _run(robot, loop, 8.0)
    return out


@pytest.mark.slow  # two whole-robot closed-loop runs
def test_same_seed_same_trajectory_to_the_bit(tmp_path: Path) -> None:
    a = _trajectory(tmp_path, 3)
    b = _trajectory(tmp_path, 3)
    assert len(a) == len(b) > 100
    assert a == b  # exact float equality: bit-identical
    moved = math.hypot(a[-1][0] - a[0][0], a[-1][1] - a[0][1]) + abs(a[-1][2] - a[0][2])
    assert moved > 0.05  # the robot actually did something


def test_the_tracks_the_behaviour_declines_reach_the_perceptions_attention(tmp_path: Path) -> None:
    # the behaviour's look-alikes (behaviours.decoys) are handed to the pipeline each tick, so attention
    # follows another candidate from the next frame on
    robot = _robot(tmp_path)
    with robot:
        loop = robot.make_loop()
        _run(robot, loop, 0.5)
        assert loop.perception.attention.declined == frozenset()
        class Declining(type(robot.behaviour)):  # type: ignore[misc]
            declined_tracks = property(lambda self: frozenset({41}))

        robot.behaviour.__class__ = Declining
        _run(robot, loop, 0.2)
        assert loop.perception.attention.declined == frozenset({41})
