"""The control loop's own cost per tick, per platform config with fake devices: everything but perception
and the simulator.

Goal (issue 6 point 5): median under 0.5 ms here. The robot is built
exactly as `robot run CONFIG --set fake=true` builds it, then timing proxies
are put on it from the outside (no change to robot/): perception.process,
and every piece of the simulator that can run inside a tick (world.step,
the byte-level fakes' poll and the pty settle, which a lockstep driver
reaches through pump() while it waits). The rendering and physics of
SimRunner.step run between ticks and are timed on their own, for
reference. The driver calls the tick makes (camera.latest, base.state,
base.drive, the head, the behaviour) are timed too, to say where the
loop's own time goes.

    own cost = Loop.tick wall time - perception.process - simulator work inside the tick

"own (compute)" is the same from the loop's own TickRecord.compute_s (no
observers); "own (tick)" is measured around the whole tick() call and so
also holds the Metrics observer `robot run` adds. Both are compared with
baselines measured in the same run (a bare Python call, a copy of a
320x240 RGB frame) so numbers from different machines can be compared.

    .venv/bin/python bench/bench_loop.py                     # every configs/*.yaml, 60 s simulated each
    .venv/bin/python bench/bench_loop.py configs/pwm.yaml --duration 20 --profile
"""

from __future__ import annotations

import argparse
import cProfile
import io
import logging
import os
import pstats
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

GOAL_MS = 0.5  # issue 6 point 5: the loop's own cost per tick, median
PARTS = ("camera.latest", "base.state", "base.drive", "pantilt", "behaviour.step", "speaker.say")


@dataclass
class Timers:
    """Accumulated perf_counter seconds per named part, reset each tick; `in_tick` says where sim time goes."""

    perf: Callable[[], float] = time.perf_counter
    cpu: Callable[[], float] = time.thread_time
    in_tick: bool = False
    tick: dict[str, float] = field(default_factory=dict)
    tick_cpu: dict[str, float] = field(default_factory=dict)  # this thread's CPU s: blind to being descheduled

    def wrap(self, obj: Any, method: str, part: str) -> None:
        """Replace obj.method by a timing proxy on the instance (the class is untouched)."""
        inner = getattr(obj, method)
        perf, cpu, tick, tick_cpu = self.perf, self.cpu, self.tick, self.tick_cpu

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0, c0 = perf(), cpu()
            try:
                return inner(*args, **kwargs)
            finally:
                if self.in_tick:
                    tick[part] = tick.get(part, 0.0) + perf() - t0
                    tick_cpu[part] = tick_cpu.get(part, 0.0) + cpu() - c0

        setattr(obj, method, timed)


def instrument(robot: Any) -> Timers:
    """Timing proxies on a built (not yet opened) robot; perception and in-tick simulator work separately."""
    t = Timers()
    t.wrap(robot.perception, "process", "perception")
    runner = robot.runner
    if runner is not None:
        t.wrap(runner.world, "step", "sim")
        for link in runner.links:
            t.wrap(link, "poll", "sim")
        for pair in runner.pairs:
            t.wrap(pair, "settle", "sim")
    t.wrap(robot.camera, "latest", "camera.latest")
    t.wrap(robot.base, "state", "base.state")
    t.wrap(robot.base, "drive", "base.drive")
    t.wrap(robot.behaviour, "step", "behaviour.step")
    if robot.pantilt is not None:
        for m in ("position", "move_to", "move_rate"):
            t.wrap(robot.pantilt, m, "pantilt")
    if robot.speaker is not None:
        t.wrap(robot.speaker, "say", "speaker.say")
    return t


@dataclass
class LoopCost:
    """Per-tick samples in seconds for one config."""

    config: str
    ticks: int = 0
    own_tick: list[float] = field(default_factory=list)
    own_compute: list[float] = field(default_factory=list)
    own_cpu: list[float] = field(default_factory=list)  # own (tick) in thread CPU time
    perception: list[float] = field(default_factory=list)
    sim_in_tick: list[float] = field(default_factory=list)
    sim_step: list[float] = field(default_factory=list)  # SimRunner.step work between two ticks
    parts: dict[str, list[float]] = field(default_factory=dict)
    frames: int = 0
    following_share: float = 0.0


SKIP_S = 2.0  # simulated s at the start (handshakes, first acquisition) left out of the samples


def measure(config: str, duration: float = 60.0, skip: float = SKIP_S, seed: int | None = None,
            profiler: cProfile.Profile | None = None) -> LoopCost:
    """Run `config` (fake devices) for `duration` simulated s, the way robot.run does, timing every tick.

    The first `skip` simulated seconds (opening handshakes, first acquisition) are not sampled.
    """
    from robot.assemble import build_robot
    from robot.config import load_config
    from robot.metrics import Metrics

    cfg = load_config(config, ["fake=true"])
    robot = build_robot(cfg, None, seed)
    if robot.runner is None:
        raise SystemExit(f"{config}: not simulated even with fake=true")
    timers = instrument(robot)
    metrics = Metrics(getattr(cfg.behaviour, "distance", 1.0), cfg.summary.tolerance)
    records: list[Any] = []
    loop = robot.make_loop([metrics, records.append])
    out = LoopCost(config)
    perf, cpu = time.perf_counter, time.thread_time
    follow = 0
    try:
        robot.open()
        runner, clock = robot.runner, robot.clock
        period, start = loop.limits.period, clock.now()
        end, next_tick, eps = start + duration, start, runner.step_s * 1e-6
        step_acc = 0.0
        while clock.now() < end - eps:
            t0 = perf()
            now = runner.step()
            step_acc += perf() - t0
            if now >= next_tick - eps and next_tick < end - eps:
                timers.tick.clear()
                timers.tick_cpu.clear()
                timers.in_tick = True
                if profiler is not None:
                    profiler.enable()
                t0, c0 = perf(), cpu()
                loop.tick(now)
                wall, used = perf() - t0, cpu() - c0
                if profiler is not None:
                    profiler.disable()
                timers.in_tick = False
                rec = records.pop()
                t0 = perf()
                runner.settle()
                step_acc += perf() - t0
                next_tick += period
                if now - start < skip:
                    step_acc = 0.0
                    continue
                tk = timers.tick
                p, s = tk.get("perception", 0.0), tk.get("sim", 0.0)
                out.own_tick.append(wall - p - s)
                out.own_compute.append(rec.compute_s - p - s)
                tc = timers.tick_cpu
                out.own_cpu.append(used - tc.get("perception", 0.0) - tc.get("sim", 0.0))
                out.perception.append(p)
                out.sim_in_tick.append(s)
                out.sim_step.append(step_acc)
                for part in PARTS:
                    if part in tk or part in out.parts:
                        out.parts.setdefault(part, []).append(tk.get(part, 0.0))
                follow += rec.state_name in ("follow", "centre")
                step_acc = 0.0
    finally:
        robot.close()
    out.ticks = len(out.own_tick)
    out.frames = loop.stats.frames_processed
    out.following_share = follow / out.ticks if out.ticks else 0.0
    return out


def baselines(repeats: int = 2000) -> dict[str, float]:
    """Machine yardsticks in seconds: one bare Python call (median over batches), one 320x240x3 frame copy."""
    def f(x: int) -> int:
        return x

    calls = []
    for _ in range(50):
        t0 = time.perf_counter()
        for i in range(repeats):
            f(i)
        calls.append((time.perf_counter() - t0) / repeats)
    frame = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    copies = []
    for _ in range(500):
        t0 = time.perf_counter()
        frame.copy()
        copies.append(time.perf_counter() - t0)
    return {"python_call_s": float(np.median(calls)), "frame_copy_s": float(np.median(copies))}


def stats_ms(values: list[float]) -> tuple[float, float, float]:
    """(median, p95, max) in ms."""
    a = np.asarray(values) * 1000.0
    return float(np.median(a)), float(np.percentile(a, 95)), float(np.max(a))


def report(results: list[LoopCost], base: dict[str, float]) -> str:
    call_us, copy_ms = base["python_call_s"] * 1e6, base["frame_copy_s"] * 1e3
    lines = [f"baselines: one Python call {call_us * 1000:.0f} ns; copy of a 320x240 RGB frame {copy_ms * 1000:.1f} us",
             "",
             "| config | ticks | own (tick) median / p95 / max ms | own (compute) median ms "
             "| own CPU median / p95 ms | x frame copy "
             "| Python calls | perception median / p95 ms | sim in tick median ms | sim step per tick median ms | goal |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        om, op, ox = stats_ms(r.own_tick)
        cm = stats_ms(r.own_compute)[0]
        um, up, _ = stats_ms(r.own_cpu)
        pm, pp, _ = stats_ms(r.perception)
        lines.append(f"| {Path(r.config).name} | {r.ticks} | {om:.3f} / {op:.3f} / {ox:.3f} | {cm:.3f} | {um:.3f} / {up:.3f} "
                     f"| {om / copy_ms:.1f} | {om * 1000 / call_us:.0f} | {pm:.2f} / {pp:.2f} "
                     f"| {stats_ms(r.sim_in_tick)[0]:.3f} | {stats_ms(r.sim_step)[0]:.2f} "
                     f"| {'ok' if om < GOAL_MS else 'OVER'} |")
    lines += ["", "where the own time goes (median / p95 ms per tick):", "",
              "| config | " + " | ".join(PARTS) + " | rest of tick |", "|---" * (len(PARTS) + 2) + "|"]
    for r in results:
        cells = []
        named = np.zeros(r.ticks)
        for part in PARTS:
            v = r.parts.get(part)
            if v is None:
                cells.append("-")
                continue
            named += np.asarray(v)
            m, p, _ = stats_ms(v)
            cells.append(f"{m:.3f} / {p:.3f}")
        rest = np.asarray(r.own_tick) - named
        m, p, _ = stats_ms(list(rest))
        lines.append(f"| {Path(r.config).name} | " + " | ".join(cells) + f" | {m:.3f} / {p:.3f} |")
    return "\n".join(lines)


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} CPUs ({model}), Python {sys.version.split()[0]}"


def main(argv: list[str] | None = None) -> int:
    from robot.progress import progress

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="*", help="platform configs (default: every configs/*.yaml)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per config")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--profile", action="store_true", help="cProfile the ticks only; print the top functions")
    args = ap.parse_args(argv)
    if not args.duration > SKIP_S:
        ap.error(f"--duration must be more than the {SKIP_S:.0f} s start-up that is not sampled, got {args.duration:g}")
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    configs = args.configs or sorted(str(p.relative_to(ROOT)) for p in (ROOT / "configs").glob("*.yaml"))
    print(f"loop cost, {machine()}, {args.duration:.0f} s simulated per config\n")
    base = baselines()
    results, profiles = [], []
    with progress(len(configs), "bench_loop", unit="config") as bar:
        for config in configs:
            prof = cProfile.Profile() if args.profile else None
            results.append(measure(config, args.duration, seed=args.seed, profiler=prof))
            profiles.append((config, prof))
            bar.update(1)
    print(report(results, base))
    for config, prof in profiles:
        if prof is None:
            continue
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(15)
        print(f"\nprofile of the ticks, {config} (includes perception and in-tick simulation):\n{buf.getvalue()}")
    return 0 if all(stats_ms(r.own_tick)[0] < GOAL_MS for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
