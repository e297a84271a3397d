"""How fast the simulation runs: the real-time factor of `robot run` per platform config, and where the time goes.

Goal (issue 12 point 4): the default world at >= 20x real time on one core.
Each config runs in this process through `robot.run.run`, the function
`robot run CONFIG --set fake=true` calls, twice:

1. clean, for the factor: simulated seconds / wall seconds of the whole
   run() (build, open, the run, close), and the same against this
   process's CPU seconds, which a busy machine inflates far less (on this
   2-core machine other jobs compete for the cores); "once built" leaves
   out the CPU time of building the robot (imports, ptys, fakes), which a
   longer run spreads thinner. The best of `--repeat` runs counts;
2. instrumented, for the split: timing proxies on the simulator's and the
   robot's parts, put on from the outside (no change to robot/) and
   restored afterwards. Time is charged to the innermost running stage,
   so the stages add up to the whole run:

   - render:        `Renderer.render` / `Renderer.draw` (the rendered camera, at its frame rate), also split
                    by step: the room's faces (`room_planes.draw_room`), the objects (`Renderer._draw`),
                    metering, blur, lens, noise and JPEG (`CameraModel`), ground truth, and the rest
                    (compositing: rays, copies, exposure); printed per drawn frame
   - ranges:        `World.raycast` / `World.raycasts` (sonar, ultrasonic, ground-truth hazard)
   - world step:    `World.step` (targets, kinematics, contacts)
   - sim devices:   the interface-level fakes' poll/state/latest (SimBase, SimCamera, SimPanTilt)
   - fakes' bytes:  the byte-level fakes (`LockstepLink.poll`) and the pty settle
   - drivers:       the real drivers' lockstep poll (draining and parsing what the fakes sent)
   - perception:    `perception.process`
   - robot tick:    the rest of `Loop.tick` (behaviour, driver calls)
   - metrics:       the summary's observers (Metrics, StopLatency)
   - other:         the runner's own loop, build, open, close

    .venv/bin/python bench/bench_sim.py                       # every configs/*.yaml, 20 s simulated each
    .venv/bin/python bench/bench_sim.py configs/sim.yaml --duration 60 --json /tmp/bench_sim.json
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

GOAL = 20.0  # issue 12 point 4: default world, real-time factor on one core
STAGES = ("render", "ranges", "world step", "sim devices", "fakes' bytes", "drivers", "perception", "robot tick",
          "metrics", "other")
# the render stage by step (each charged to the innermost, as the stages are); "render: compositing" is what is
# left of `Renderer.draw`: the rays, the static layer's copies, exposure and white balance, highlights
RENDER_STEPS = ("render: room", "render: objects", "render: compositing", "render: metering", "render: blur",
                "render: lens", "render: noise+JPEG", "render: truth")


class StageClock:
    """Exclusive time per stage: a stack of running stages, each interval charged to the innermost one."""

    def __init__(self, perf: Callable[[], float] = time.perf_counter,
                 cpu: Callable[[], float] = time.thread_time) -> None:
        self._perf, self._cpu = perf, cpu
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._stack = ["other"]
        self._mark = (perf(), cpu())

    def _charge(self) -> None:
        now = (self._perf(), self._cpu())
        top = self._stack[-1]
        self.wall[top] = self.wall.get(top, 0.0) + now[0] - self._mark[0]
        self.cpu[top] = self.cpu.get(top, 0.0) + now[1] - self._mark[1]
        self._mark = now

    def enter(self, stage: str) -> None:
        self._charge()
        self._stack.append(stage)
        self.calls[stage] = self.calls.get(stage, 0) + 1

    def leave(self) -> None:
        self._charge()
        self._stack.pop()

    def finish(self) -> None:
        """Charge the time since the last mark (to `other` when nothing is running)."""
        self._charge()

    def timed(self, fn: Callable[..., Any], stage: str) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            self.enter(stage)
            try:
                return fn(*args, **kwargs)
            finally:
                self.leave()

        run.__wrapped__ = fn  # type: ignore[attr-defined]
        return run


@contextlib.contextmanager
def patched(targets: list[tuple[Any, str, str]], clock: StageClock) -> Iterator[None]:
    """Wrap each (owner, attribute, stage) for the duration; owners are classes or instances. Restores all."""
    saved = []
    try:
        for owner, attr, stage in targets:
            if not hasattr(owner, attr):
                continue
            had_own = attr in vars(owner)
            old = vars(owner)[attr] if had_own else None
            saved.append((owner, attr, had_own, old))
            setattr(owner, attr, clock.timed(getattr(owner, attr), stage))
        yield
    finally:
        for owner, attr, had_own, old in reversed(saved):
            if had_own:
                setattr(owner, attr, old)
            else:
                delattr(owner, attr)


def _class_targets() -> list[tuple[Any, str, str]]:
    from drivers.pty_pair import PtyPair
    from fakes import render, sim_devices, world
    from fakes.runner import LockstepLink
    from robot import metrics
    from robot.loop import Loop

    from fakes import camera_model

    out: list[tuple[Any, str, str]] = [
        (render.Renderer, "render", "render: compositing"), (render.Renderer, "draw", "render: compositing"),
        (render, "draw_room", "render: room"), (render.Renderer, "_draw", "render: objects"),
        (camera_model.CameraModel, "meter", "render: metering"), (render.Renderer, "_blur", "render: blur"),
        (camera_model.CameraModel, "distort_image", "render: lens"),
        (camera_model.CameraModel, "quantise", "render: noise+JPEG"), (render, "frame_truth", "render: truth"),
        (world.World, "raycast", "ranges"), (world.World, "raycasts", "ranges"),
        (world.World, "step", "world step"),
        (LockstepLink, "poll", "fakes' bytes"), (PtyPair, "settle", "fakes' bytes"),
        (Loop, "tick", "robot tick"),
        (metrics.Metrics, "__call__", "metrics"), (metrics.StopLatency, "on_step", "metrics"),
        (metrics.StopLatency, "on_tick", "metrics"),
    ]
    for cls in (sim_devices.SimBase, sim_devices.SimCamera, sim_devices.SimPanTilt):
        for attr in ("poll", "state", "latest", "position"):
            if attr in vars(cls):
                out.append((cls, attr, "sim devices"))
    return out


@contextlib.contextmanager
def instrumented(clock: StageClock) -> Iterator[list]:
    """Stage proxies on the classes, and on each robot `robot.run.run` builds meanwhile (its perception and
    its lockstep drivers' poll). Yields the robots built."""
    import robot.run as rr

    built: list = []
    original = rr.build_robot

    def build(*args: Any, **kwargs: Any):
        robot = original(*args, **kwargs)
        robot.perception.process = clock.timed(robot.perception.process, "perception")
        if robot.runner is not None:
            for dev in robot.runner.devices:
                if not type(dev).__module__.startswith("fakes."):
                    dev.poll = clock.timed(dev.poll, "drivers")
        built.append(robot)
        return robot

    rr.build_robot = build
    try:
        with patched(_class_targets(), clock):
            yield built
    finally:
        rr.build_robot = original


@dataclass
class SimSpeed:
    """One config's figures: the clean run's factors and the instrumented run's split (CPU s per stage)."""

    config: str
    sim_s: float = 0.0
    wall_s: float = 0.0
    cpu_s: float = 0.0
    build_cpu_s: float = 0.0  # of cpu_s, building the robot (before the first step)
    frames: int = 0
    ticks: int = 0
    within: float | None = None
    split_cpu: dict[str, float] = field(default_factory=dict)
    split_wall: dict[str, float] = field(default_factory=dict)
    calls: dict[str, int] = field(default_factory=dict)

    @property
    def factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("nan")

    @property
    def cpu_factor(self) -> float:
        return self.sim_s / self.cpu_s if self.cpu_s > 0 else float("nan")

    @property
    def run_cpu_factor(self) -> float:
        """Simulated s per CPU s once the robot is built: what a longer run tends to."""
        run = self.cpu_s - self.build_cpu_s
        return self.sim_s / run if run > 0 else float("nan")


def _run(config: str, duration: float, seed: int | None, overrides: list[str],
         build_cpu: list[float] | None = None) -> dict[str, Any]:
    """One `robot.run.run`; appends the CPU s spent building the robot (ptys, fakes, imports) to `build_cpu`."""
    import robot.run as rr
    from robot.config import load_config

    cfg = load_config(config, overrides)
    original = rr.build_robot

    def build(*args: Any, **kwargs: Any):
        c0 = time.process_time()
        try:
            return original(*args, **kwargs)
        finally:
            if build_cpu is not None:
                build_cpu.append(time.process_time() - c0)

    rr.build_robot = build
    try:
        code, summary = rr.run(cfg, seed=seed, duration=duration, out=io.StringIO(), status=False)
    finally:
        rr.build_robot = original
    if code != 0:
        raise SystemExit(f"{config}: robot run ended with exit code {code} ({summary.get('exit_reason')})")
    return summary


def measure(config: str, duration: float = 20.0, seed: int | None = None, split: bool = True,
            repeat: int = 1) -> SimSpeed:
    """Run `config` with its fakes for `duration` simulated s: clean for the factor (best of `repeat`
    runs: other jobs on the machine only ever slow a run down), then instrumented."""
    overrides = [] if Path(config).name == "sim.yaml" else ["fake=true"]
    out = SimSpeed(config)
    for _ in range(max(1, repeat)):
        built: list[float] = []
        w0, c0 = time.perf_counter(), time.process_time()
        summary = _run(config, duration, seed, overrides, built)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        out.wall_s = wall if out.wall_s == 0 else min(out.wall_s, wall)
        if out.cpu_s == 0 or cpu < out.cpu_s:
            out.cpu_s, out.build_cpu_s = cpu, sum(built)
    out.sim_s = float(summary["sim_time_s"])
    out.frames, out.ticks = int(summary["frames_processed"]), int(summary["ticks"])
    out.within = summary.get("within_tolerance_share")
    if split:
        clock = StageClock()
        with instrumented(clock):
            _run(config, duration, seed, overrides)
        clock.finish()
        out.split_cpu, out.split_wall, out.calls = dict(clock.cpu), dict(clock.wall), dict(clock.calls)
        for d in (out.split_cpu, out.split_wall):  # the render stage: the sum of its steps
            d["render"] = sum(v for k, v in d.items() if k.startswith("render: "))
        out.calls["render"] = out.calls.get("render: compositing", 0)  # Renderer.draw: one per drawn frame
    return out


def report(results: list[SimSpeed]) -> str:
    lines = ["| config | simulated s | wall s | real-time factor (wall) | CPU s | real-time factor (CPU) "
             "| of it building the robot, CPU s | real-time factor (CPU, once built) "
             "| frames processed | ticks | within tolerance |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {Path(r.config).name} | {r.sim_s:.1f} | {r.wall_s:.2f} | {r.factor:.1f}x | {r.cpu_s:.2f} "
                     f"| {r.cpu_factor:.1f}x | {r.build_cpu_s:.2f} | **{r.run_cpu_factor:.1f}x** "
                     f"| {r.frames} | {r.ticks} | "
                     f"{'n/a' if r.within is None else f'{r.within * 100:.0f} %'} |")
    split = [r for r in results if r.split_cpu]
    if split:
        lines += ["", "time split by stage, CPU s per 10 simulated s (share of the instrumented run):", "",
                  "| config | " + " | ".join(STAGES) + " |", "|---" * (len(STAGES) + 1) + "|"]
        for r in split:
            total = sum(v for k, v in r.split_cpu.items() if not k.startswith("render:")) or 1.0
            k = 10.0 / r.sim_s if r.sim_s > 0 else 0.0
            cells = [f"{r.split_cpu.get(s, 0.0) * k:.3f} ({100 * r.split_cpu.get(s, 0.0) / total:.0f} %)"
                     for s in STAGES]
            lines.append(f"| {Path(r.config).name} | " + " | ".join(cells) + " |")
        lines += ["", "the render stage by step, CPU ms per drawn frame (share of the render stage):", "",
                  "| config | frames drawn | " + " | ".join(st.split(": ")[1] for st in RENDER_STEPS) + " |",
                  "|---" * (len(RENDER_STEPS) + 2) + "|"]
        for r in split:
            n = max(1, r.calls.get("render", 0))
            rt = r.split_cpu.get("render", 0.0) or 1.0
            cells = [f"{r.split_cpu.get(st, 0.0) / n * 1e3:.2f} ({100 * r.split_cpu.get(st, 0.0) / rt:.0f} %)"
                     for st in RENDER_STEPS]
            lines.append(f"| {Path(r.config).name} | {n} | " + " | ".join(cells) + " |")
        lines += ["", "calls per stage (instrumented run):", "",
                  "| config | " + " | ".join(STAGES[:-1]) + " |", "|---" * len(STAGES) + "|"]
        for r in split:
            lines.append(f"| {Path(r.config).name} | " + " | ".join(str(r.calls.get(s, 0)) for s in STAGES[:-1])
                         + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from bench.bench_loop import machine
    from robot.progress import progress

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="*", help="platform configs (default: every configs/*.yaml)")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per config")
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--no-split", action="store_true", help="only the clean run (no stage split)")
    ap.add_argument("--repeat", type=int, default=1, help="clean runs per config; the best counts")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    configs = args.configs or sorted(str(p.relative_to(ROOT)) for p in (ROOT / "configs").glob("*.yaml"))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"simulation speed, {machine()}, {args.duration:.0f} s simulated per config, best of {args.repeat}, "
          f"load average {load:.1f} at the start\n")
    measure(configs[0], 0.5, split=False)  # warm-up: imports and first-use caches are not the simulator's speed
    results = []
    with progress(len(configs), "bench_sim", unit="config") as bar:
        for c in configs:
            results.append(measure(c, args.duration, args.seed, split=not args.no_split, repeat=args.repeat))
            bar.update(1)
    print(report(results))
    if args.json:
        Path(args.json).write_text(json.dumps([{
            "config": r.config, "sim_s": r.sim_s, "wall_s": round(r.wall_s, 3), "cpu_s": round(r.cpu_s, 3),
            "factor": round(r.factor, 2), "cpu_factor": round(r.cpu_factor, 2), "build_cpu_s": round(r.build_cpu_s, 3),
            "run_cpu_factor": round(r.run_cpu_factor, 2), "frames": r.frames,
            "ticks": r.ticks, "within_tolerance_share": r.within,
            "split_cpu_s": {k: round(v, 4) for k, v in r.split_cpu.items()}, "calls": r.calls} for r in results],
            indent=2) + "\n")
    default = [r for r in results if Path(r.config).name == "sim.yaml"]
    return 0 if all(r.run_cpu_factor >= GOAL for r in default) else 1


if __name__ == "__main__":
    sys.exit(main())
