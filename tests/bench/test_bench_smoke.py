"""The loop-cost and endurance benchmarks still run: a few simulated seconds of each core function.

These check counts and bookkeeping, never a timing threshold (the numbers
belong in docs/readme/bench.md, measured by the scripts).
"""

from __future__ import annotations

import math
from collections import deque
from types import SimpleNamespace

import robot.run as robot_run
from bench.bench_loop import Timers, baselines, measure, report
from bench.endurance import MemorySampler, observing, rss_kb, run_one, trim_fake_records, verdict


def test_loop_cost_samples_every_tick_and_separates_perception_from_the_drivers():
    # pwm: the real MAVLink driver against its byte-level fake over a pty, so the pty/link proxies are exercised
    r = measure("configs/pwm.yaml", duration=3.0, skip=1.0)
    loop_rate = 20.0
    assert abs(r.ticks - 2.0 * loop_rate) <= 1
    series = [r.own_tick, r.own_compute, r.own_cpu, r.perception, r.sim_in_tick, r.sim_step, *r.parts.values()]
    assert all(len(s) == r.ticks for s in series)
    assert r.frames > r.ticks  # the camera ran before the skipped second too; perception ran on (nearly) every tick
    assert sum(1 for p in r.perception if p > 0) >= r.ticks - 2
    assert all(s > 0 for s in r.sim_step)  # rendering and physics happen between ticks
    assert min(r.own_tick) >= 0.0 and min(r.own_compute) >= 0.0  # nested timers never exceed the tick
    assert all(o >= c for o, c in zip(r.own_tick, r.own_compute))  # the tick wall also holds the observers
    assert {"base.drive", "base.state", "behaviour.step", "camera.latest"} <= set(r.parts)
    text = report([r], baselines(repeats=50))
    assert "pwm.yaml" in text and "base.drive" in text


def test_timers_only_count_inside_a_tick():
    calls = iter([0.0, 10.0, 10.5])  # outside a tick only the start is read
    cpu = iter([0.0, 3.0, 3.25])
    t = Timers(perf=lambda: next(calls), cpu=lambda: next(cpu))
    obj = SimpleNamespace(f=lambda x: x * 2)
    t.wrap(obj, "f", "part")
    assert obj.f(2) == 4 and t.tick == {}  # outside a tick: not counted
    t.in_tick = True
    assert obj.f(3) == 6 and t.tick == {"part": 0.5} and t.tick_cpu == {"part": 0.25}


def test_endurance_samples_memory_each_interval_and_restores_run():
    original = robot_run.build_robot
    r = run_one("configs/sim.yaml", duration=6.0, interval=2.0, warmup=2.0)
    assert robot_run.build_robot is original
    s = r["summary"]
    assert s["exit_reason"] == "duration" and s["ticks"] == 120
    assert [round(x["sim_t"]) for x in r["samples"]] == [2, 4]
    assert all(x["rss_kb"] > 0 and x["objects"] > 0 for x in r["samples"])
    assert r["rss_warm_mb"] is not None and math.isfinite(r["rss_growth_mb"])
    # growth is the last in-run sample against the warm-up reference (rounded to 0.1 MB in the result)
    assert abs(r["rss_growth_mb"] - (r["samples"][-1]["rss_kb"] / 1024 - r["rss_warm_mb"])) <= 0.06
    assert r["end_state"] in {"search", "centre", "follow", "wait_on_obstacle", "reacquire"}


def test_sampler_shares_and_observer_hook():
    rec = lambda t, state, seen: SimpleNamespace(  # noqa: E731
        now=t, state_name=state, percept=SimpleNamespace(followed=object() if seen else None))
    m = MemorySampler(interval=1.0, warmup=1.0)
    for i in range(20):  # 10 Hz; the tick that reaches a sample time belongs to that sample
        m(rec(i * 0.1, "follow" if i <= 10 else "search", i <= 10))
    assert len(m.samples) == 1 and m.samples[0].follow_share == 1.0 and m.warm_census is not None
    m(rec(2.0, "search", False))
    assert len(m.samples) == 2 and m.samples[1].follow_share == 0.0 and m.samples[1].seen_share == 0.0
    assert rss_kb() > 0
    original = robot_run.build_robot
    with observing(lambda rec: None) as robots:
        assert robot_run.build_robot is not original  # run() now builds through the wrapper
    assert robot_run.build_robot is original and robots == []


def test_verdict_names_each_failure():
    ok = {"summary": {"exit_reason": "duration"}, "rss_growth_mb": 1.0, "end_state": "follow"}
    assert verdict(ok) == []
    bad = {"summary": {"exit_reason": "camera-stale"}, "rss_growth_mb": 12.5, "end_state": "search"}
    reasons = verdict(bad)
    assert len(reasons) == 3
    assert "camera-stale" in reasons[0] and "12.5 MB" in reasons[1] and "search" in reasons[2]


def test_trim_fake_records_keeps_the_newest_in_lists_and_deques():
    lst, dq = list(range(10)), deque(range(7), maxlen=100)
    links = [SimpleNamespace(core=SimpleNamespace(received=lst)), SimpleNamespace(core=SimpleNamespace(received=dq)),
             SimpleNamespace(core=SimpleNamespace())]
    robot = SimpleNamespace(runner=SimpleNamespace(links=links))
    assert trim_fake_records(robot, 3) == 7 + 4
    assert lst == [7, 8, 9] and list(dq) == [4, 5, 6]
    assert trim_fake_records(robot, 3) == 0 and trim_fake_records(None, 3) == 0


def test_sim_speed_bench_splits_a_real_run_by_stage_and_restores_the_classes():
    from bench.bench_sim import RENDER_STEPS, STAGES, measure, report
    from fakes.render import Renderer
    from fakes.world import World

    render, raycasts = Renderer.draw, World.raycasts
    r = measure("configs/sim.yaml", duration=2.0)
    assert Renderer.draw is render and World.raycasts is raycasts  # proxies removed afterwards
    assert r.sim_s == 2.0 and r.ticks == 40 and r.cpu_s > 0 and r.wall_s > 0
    assert set(r.split_cpu) <= set(STAGES) | set(RENDER_STEPS) and all(v >= 0 for v in r.split_cpu.values())
    steps = [r.split_cpu.get(st, 0.0) for st in RENDER_STEPS]  # the render stage is the sum of its steps
    assert math.isclose(r.split_cpu["render"], sum(steps)) and all(v > 0 for v in steps)
    assert 0 < r.calls["render: room"] <= r.calls["render"]  # the room again only when the camera moved
    assert r.calls["world step"] == 400  # 2 s of 5 ms physics steps
    assert r.calls["perception"] == r.frames
    assert 0 < r.calls["render"] <= r.frames + 1  # frames drawn only when the loop took them
    assert r.calls["ranges"] > 0 and r.split_cpu["render"] > 0
    text = report([r])
    assert "sim.yaml" in text and "real-time factor" in text and "world step" in text and "noise+JPEG" in text


def test_stage_clock_charges_each_interval_to_the_innermost_stage():
    from bench.bench_sim import StageClock

    ticks = iter([0.0, 1.0, 3.0, 6.0, 10.0, 15.0])  # construction, enter a, enter b, leave b, leave a, finish
    clock = StageClock(perf=lambda: 0.0, cpu=lambda: next(ticks))
    clock.enter("a")
    clock.enter("b")
    clock.leave()
    clock.leave()
    clock.finish()
    assert clock.cpu == {"other": 1.0 + 5.0, "a": 2.0 + 4.0, "b": 3.0}
    assert clock.calls == {"a": 1, "b": 1}


def test_scenario_bench_rows_and_verdict_from_a_report():
    from bench.bench_scenarios import row, verdict
    from robot.scenarios import distribution

    runs = [{"seed": s, "within_tolerance_share": v, "longest_loss_s": l, "times_lost": 1, "time_to_acquire_s": 1.0,
             "distance_error_m.median": 0.1, "bearing_error_deg.median": 2.0, "time_factor": 3.0}
            for s, v, l in ((1, 0.95, 0.5), (2, 0.6, 3.5), (3, 0.92, 1.0))]
    report = {"config": "configs/sim.yaml", "worlds": 3, "metrics": distribution(runs), "runs": runs,
              "lost_over_3s": [2], "never_acquired": []}
    text = row(report, 90.0)
    assert text.startswith("| sim.yaml | 3 | 0.92 |") and "(seed 2)" in text and "| 1.5 |" in text
    miss = verdict(report)
    assert any("p10" in m for m in miss) and any("[2]" in m for m in miss)
    assert not any("median" in m for m in miss)


def test_colour_world_bench_counts_frames_of_a_few_worlds():
    from bench.bench_colour_worlds import evaluate

    found, seen, others = evaluate("configs/sim.yaml", worlds=2)
    assert 0 < seen <= 8 and 0 <= found <= seen and others >= 0
    none, seen2, _ = evaluate("configs/sim.yaml", [
        "perception.target.colours=[{name: x, space: hsv, centre: [60, 210, 150], lower: [2, 10, 10], upper: [2, 10, 10]}]"],
        worlds=2)
    assert seen2 == seen and none == 0  # a green class never finds the red ball


def test_render_bench_times_every_size_moving_and_still() -> None:
    from bench.bench_render import SIZES, measure
    figures = measure(frames=1)
    assert set(figures) == {f"{w}x{h}_{k}" for w, h in SIZES for k in ("moving", "still")}
    assert all(ms > 0 for ms in figures.values())


def test_bench_loop_refuses_a_duration_with_nothing_to_sample(capsys):
    """--duration 2 used to end in an IndexError from an empty percentile; now a usage error says why."""
    import pytest

    from bench.bench_loop import main

    with pytest.raises(SystemExit) as exc:
        main(["configs/sim.yaml", "--duration", "2"])
    assert exc.value.code == 2
    assert "--duration must be more than the 2 s start-up" in capsys.readouterr().err
