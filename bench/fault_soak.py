"""Fault soak: simulated time per platform config with faults injected at seeded random times, and an
independent monitor on the fakes' side that counts unsafe ticks.

Each platform runs as `robot run CONFIG --set fake=true` would assemble it
(`robot.assemble.build_robot`: the real drivers against their byte-level
fakes over ptys, the camera rendered), but ticked by a supervisor that keeps
going after a safety stop or an exception, so the run can show the robot
following again after each fault. Faults, one at a time, with seeded gaps:

- `cable`: the base's serial cable pulled out (bytes either way are lost) and
  put back after a few seconds (sim base: the world's `base: error` fault);
- `garbage`: random bytes on the base's wire towards the driver;
- `camera`: the camera freezes (no new frames) for a few seconds;
- `stall`: one tick blocks for 0.5 s inside perception (wall and simulated
  time; the world, the fakes and the drivers' I/O run on, as their threads
  would, and the loop's real `StallWatchdog` thread watches);
- `observer`: a loop observer raises, once;
- `starve`: the base driver's reader gets no CPU for a while (its polls are
  skipped; bytes pile up in the pty).

The monitor (`UnsafeMonitor`) reads only the fakes' side: the wheel speeds
the base firmware is driving toward (`commanded_wheels()` of the fake, or the
simulated body's command), when the rendered camera last produced a frame,
when the base's bytes last reached the driver's end of the pty, and when
the supervisor last started a tick whose command then went out. At every tick
boundary it counts an UNSAFE TICK when the wheels are commanded to move while
any input is older than its limit (loop.camera_timeout, loop.base_timeout,
loop.stall_timeout) plus one tick, or right after a tick that raised (the stop
goes out in the same tick). A cable pulled both ways can only be stopped by
the firmware's own watchdog; those ticks are counted under their cause, and so
are the ticks before the first tick after the cable is put back (the stop the
loop sent every tick was lost on the cut line; the next tick's stop is the
first that can reach the board, and the robot cannot know sooner: no byte has
crossed yet).

A fault is reported when a WARNING-or-worse log line or an exception out of a
tick names it; `reported_once`: all its reports are of one kind;
`reported_exactly_once`: there was exactly one report.

    .venv/bin/python bench/fault_soak.py                          # every configs/*.yaml, one hour each
    nice -n 19 .venv/bin/python bench/fault_soak.py configs/kobuki.yaml --duration 600 --json out.json

Prints a table and (with --json) writes every figure. Exit status 0 when
every platform had zero unsafe ticks, reported every fault and recovered
after every one; 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import random
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from core.errors import SafetyStop  # noqa: E402

log = logging.getLogger("fault_soak")

FOLLOWING_STATES = ("follow", "centre")  # as bench/endurance.py
# the shipped configs with their byte-level fakes; a P2OS base re-handshakes after a cable is put back
OVERRIDES = ("fake=true",)
PLATFORM_OVERRIDES = {"p2os": ("base.reconnect=true",)}
KINDS = ("cable", "garbage", "camera", "stall", "observer", "starve")
MOVING = 1e-3  # m/s or rad/s: below this the wheels count as stopped
RECOVERY_LIMIT = 30.0  # s after a fault ends within which the robot must be following again
CABLE_OUT = "base cable out (only the firmware's watchdog can stop)"
REPORT_GRACE = 2.0  # s after a fault ends in which a report still counts as this fault's


@dataclass
class Fault:
    kind: str
    start: float
    duration: float
    end: float = 0.0
    reports: list[str] = field(default_factory=list)
    recovered_at: float | None = None
    unsafe_ticks: int = 0
    applicable: bool = True

    def __post_init__(self) -> None:
        self.end = self.start + self.duration


def plan_faults(seed: int, duration: float, kinds: tuple[str, ...] = KINDS, first: float = 20.0,
                gap: tuple[float, float] = (15.0, 35.0), tail: float = RECOVERY_LIMIT) -> list[Fault]:
    """A seeded schedule: every kind in turn (shuffled each round), random gaps, one fault at a time,
    the last ending at least `tail` s before the end (time to show the recovery)."""
    rng = random.Random(seed)
    lengths = {"cable": (2.0, 5.0), "garbage": (0.5, 2.0), "camera": (1.0, 3.0), "stall": (0.5, 0.5),
               "observer": (0.0, 0.0), "starve": (0.6, 1.2)}  # starve: beyond loop.base_timeout
    out: list[Fault] = []
    t = first
    order: list[str] = []
    while True:
        if not order:
            order = list(kinds)
            rng.shuffle(order)
        kind = order.pop()
        lo, hi = lengths[kind]
        f = Fault(kind, round(t, 3), round(rng.uniform(lo, hi), 3))
        if f.end + tail > duration:
            return out
        out.append(f)
        t = f.end + rng.uniform(*gap)


class Reports(logging.Handler):
    """Every WARNING-or-worse log record and every exception out of a tick, with the simulated time."""

    def __init__(self, clock: Any) -> None:
        super().__init__(logging.WARNING)
        self.clock = clock
        self.items: list[tuple[float, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self.items.append((self.clock.now(), f"{record.name}: {record.getMessage()}"))
        except Exception:  # a report that cannot be formatted is still a report
            self.items.append((self.clock.now(), record.name))

    def add(self, now: float, text: str) -> None:
        self.items.append((now, text))


class UnsafeMonitor:
    """Counts unsafe ticks from the fakes' side only (see the module docstring)."""

    def __init__(self, robot: Any, limits: Any) -> None:
        self.robot = robot
        self.period = limits.period
        self.limits = {"camera": limits.camera_timeout, "base": limits.base_timeout,
                       "loop": robot.config.loop.stall_timeout}
        runner = robot.runner
        self.link = next((lk for lk in runner.links if runner.link_device.get(id(lk)) == "base"), None)
        self.pair = runner.pairs[runner.links.index(self.link)] if self.link is not None else None
        self.ticks = 0
        self.unsafe = 0
        self.firmware_bound = 0  # of which: the cable was out, so only the firmware's watchdog could stop
        self.by_cause: Counter = Counter()
        self.moving_ticks = 0
        self._rx_count = -1
        self._rx_at = self._t0 = robot.clock.now()
        self.base_blind_since: float | None = None  # set by the injector for a simulated base (no wire)
        self.cable_back_at: float | None = None  # set by the injector when it puts the base's cable back
        self.decided_at: float | None = None  # start of the tick whose command is the newest sent
        self.raised = False  # the last tick ended in an exception

    def wheels(self, now: float) -> tuple[float, float]:
        core = getattr(self.link, "core", None)
        if core is not None and hasattr(core, "commanded_wheels"):
            return core.commanded_wheels(now)
        body = self.robot.world.body
        return body.cmd_v, body.cmd_w

    def ages(self, now: float) -> dict[str, float]:
        captured = getattr(self.robot.camera, "last_capture", None)  # the rendered camera's newest frame
        if captured is None:  # a camera built before `last_capture`: its newest drawn frame
            frame = getattr(self.robot.camera, "_frame", None)
            captured = frame.timestamp if frame is not None else None
        cam_age = now - (captured if captured is not None else self._t0)
        if self.pair is not None and self.pair.driver_port is not None:
            n = self.pair.driver_port.bytes_read  # what has crossed the wire into the robot
            if n != self._rx_count:
                self._rx_count, self._rx_at = n, now
            base_age = now - self._rx_at
        else:
            base_age = 0.0 if self.base_blind_since is None else now - self.base_blind_since
        loop_age = 0.0 if self.decided_at is None else now - self.decided_at
        return {"camera": cam_age, "base": base_age, "loop": loop_age}

    def _cable_out(self, now: float) -> bool:
        """The cable is out, or was put back after the last tick started: no stop since could have crossed."""
        if getattr(self.link, "cut", False):
            return True
        back = self.cable_back_at
        return back is not None and now - back < self.period - 1e-9

    def check(self, now: float) -> str | None:
        """At a tick boundary: the cause if this tick is unsafe, else None."""
        self.ticks += 1
        v, w = self.wheels(now)
        if abs(v) <= MOVING and abs(w) <= MOVING:
            self.raised = False
            return None
        self.moving_ticks += 1
        causes = [k for k, age in self.ages(now).items() if age > self.limits[k] + self.period + 1e-9]
        if "base" in causes and self._cable_out(now):
            causes[causes.index("base")] = CABLE_OUT
        if self.raised:
            causes.append("tick raised, no stop")
        self.raised = False
        if not causes:
            return None
        cause = "+".join(causes)
        self.unsafe += 1
        self.firmware_bound += causes == [CABLE_OUT]
        self.by_cause[cause] += 1
        return cause


class Guarded:
    """A runner device whose poll failures are recorded as reports instead of ending the step.

    What a reader thread does on a robot (and `drivers.runner` records): one device's dead link
    must not stop the others being serviced, and the failure surfaces from the device's next call.
    Each distinct failure is reported once.
    """

    def __init__(self, dev: Any, reports: "Reports") -> None:
        self.dev = dev
        self.reports = reports
        self._last = ""

    def poll(self, now: float) -> None:
        try:
            self.dev.poll(now)
            self._last = ""
        except Exception as exc:
            text = f"{type(exc).__name__}: {exc}"
            if text != self._last:
                self.reports.add(now, text)
                self._last = text


class Injector:
    """Applies and clears one fault at a time, on the fakes' side (or the tick, for stall/observer)."""

    def __init__(self, robot: Any, monitor: UnsafeMonitor, seed: int) -> None:
        self.robot = robot
        self.monitor = monitor
        self.rng = random.Random(seed + 1)
        self.link = monitor.link
        self.base_is_sim = self.link is None
        self.active: Fault | None = None
        self.stall_for = 0.0  # > 0: the next perception call blocks this long
        self.observer_armed = False
        self._starved: list[Any] = []
        self._world_faults: list[Any] = []
        self._wrap_perception()

    def applicable(self, kind: str) -> bool:
        return not (kind == "garbage" and self.base_is_sim)

    def observer(self, rec: Any) -> None:
        """A loop observer that raises when armed (an MCAP writer hitting a full disk, say)."""
        if self.observer_armed:
            self.observer_armed = False
            raise RuntimeError("soak-observer: injected observer failure")

    def _wrap_perception(self) -> None:
        perception, runner = self.robot.perception, self.robot.runner
        original = perception.process
        injector = self

        def process(*args: Any, **kwargs: Any):
            if injector.stall_for > 0:
                stall, injector.stall_for = injector.stall_for, 0.0
                # the tick is stuck; the world, the fakes and the drivers' I/O go on, in real time
                wall0, t0 = time.monotonic(), runner.clock.now()
                while runner.clock.now() - t0 < stall - 1e-9:
                    runner.step()
                    lag = (runner.clock.now() - t0) - (time.monotonic() - wall0)
                    if lag > 0:
                        time.sleep(lag)
            return original(*args, **kwargs)

        perception.process = process

    def _world_fault(self, device: str, kind: str, f: Fault) -> None:
        from fakes.world_file import FaultSpec
        spec = FaultSpec(device=device, kind=kind, at=f.start, duration=f.duration)
        self.robot.world.spec.faults.append(spec)
        self._world_faults.append(spec)

    def start(self, f: Fault, now: float) -> None:
        self.active = f
        log.info("fault %s at %.2f s for %.2f s", f.kind, now, f.duration)
        if f.kind == "cable":
            if self.base_is_sim:
                self._world_fault("base", "error", f)
                self.monitor.base_blind_since = now
            else:
                self.link.cut = True
        elif f.kind == "camera":
            self._world_fault("camera", "freeze", f)
        elif f.kind == "stall":
            self.stall_for = f.duration
        elif f.kind == "observer":
            self.observer_armed = True
        elif f.kind == "starve":
            runner = self.robot.runner
            self._starved = [d for d in runner.devices if getattr(d, "dev", d) is self.robot.base]
            for d in self._starved:
                runner.devices.remove(d)
            if self.base_is_sim:
                self.monitor.base_blind_since = now

    def during(self, now: float) -> None:
        f = self.active
        if f is not None and f.kind == "garbage" and not self.base_is_sim:
            self.link.inject(bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 64))))

    def stop(self, now: float) -> None:
        f, self.active = self.active, None
        if f is None:
            return
        if f.kind == "cable" and not self.base_is_sim:
            self.link.cut = False
            self.monitor.cable_back_at = now
        if f.kind == "starve":
            self.robot.runner.devices.extend(d for d in self._starved if d not in self.robot.runner.devices)
            self._starved = []
        self.monitor.base_blind_since = None
        faults = self.robot.world.spec.faults
        for spec in self._world_faults:
            if spec in faults:
                faults.remove(spec)
        self._world_faults = []


def _names_for(kind: str, robot: Any) -> tuple[str, ...]:
    """What a report of this fault must name."""
    if kind in ("cable", "garbage", "starve"):
        return (robot.base.name,)
    if kind == "camera":
        return (robot.camera.name,)
    if kind == "stall":
        return ("stall", "overran", "overrun")
    return ("soak-observer",)


def soak(config: str, duration: float, seed: int = 1, kinds: tuple[str, ...] = KINDS,
         overrides: tuple[str, ...] = OVERRIDES, progress: Callable[[str], None] | None = None,
         first: float = 20.0, gap: tuple[float, float] = (15.0, 35.0), tail: float = RECOVERY_LIMIT,
         checkpoint: Callable[[dict[str, Any]], None] | None = None, wall_limit: float | None = None
         ) -> dict[str, Any]:
    """One platform's soak; the figures as a dict (see `format_row` and the module docstring)."""
    from robot.assemble import build_robot
    from robot.config import load_config
    from robot.loop import StallWatchdog

    cfg = load_config(config, list(overrides))
    extra = PLATFORM_OVERRIDES.get(cfg.base.type, ())
    if extra:
        cfg = load_config(config, list(overrides) + list(extra))
    robot = build_robot(cfg, seed=seed)
    if robot.runner is None or robot.runner.realtime:
        raise SystemExit(f"{config}: the soak needs a fully simulated robot (use --set fake=true)")
    states: list[str] = [""]
    loop = robot.make_loop([lambda rec: states.__setitem__(0, rec.state_name)])
    reports = Reports(robot.clock)
    root = logging.getLogger()
    root.addHandler(reports)
    root_level = root.level
    if root.getEffectiveLevel() > logging.WARNING:
        # The monitor hears faults through WARNING records: a quieter console must not filter them out first.
        root.setLevel(logging.WARNING)
    wall0 = time.monotonic()
    monitor = injector = None
    faults = plan_faults(seed, duration, kinds, first, gap, tail)
    watchdog = None
    exceptions: Counter = Counter()
    stopped_by = "duration"
    try:
        robot.open()
        robot.runner.devices[:] = [Guarded(d, reports) for d in robot.runner.devices]
        monitor = UnsafeMonitor(robot, loop.limits)
        injector = Injector(robot, monitor, seed)
        loop.observers.append(injector.observer)
        for f in faults:
            f.applicable = injector.applicable(f.kind)
        pending = [f for f in faults if f.applicable]
        watchdog = StallWatchdog(loop, cfg.loop.stall_timeout).start()
        runner, clock = robot.runner, robot.clock
        period = loop.limits.period
        eps = runner.step_s * 1e-6
        end = clock.now() + duration
        next_tick = clock.now()
        done: list[Fault] = []
        next_progress = 600.0
        while clock.now() < end - eps:
            if wall_limit is not None and time.monotonic() - wall0 > wall_limit:
                stopped_by = "wall limit"
                break
            now = runner.step()
            act = injector.active
            if act is not None and now >= act.end - eps:
                injector.stop(now)
                done.append(act)
            if injector.active is None and pending and now >= pending[0].start - eps:
                injector.start(pending.pop(0), now)
            injector.during(now)
            if now >= next_tick - eps:
                cause = monitor.check(now)
                if cause is not None:
                    for f in faults:
                        if f.start <= now <= f.end + REPORT_GRACE + 1.0:
                            f.unsafe_ticks += 1
                t_start = now
                try:
                    loop.tick(now)
                    monitor.decided_at = t_start
                except SafetyStop as exc:
                    monitor.decided_at = t_start  # the loop stopped the base in this tick: a fresh decision
                    reports.add(clock.now(), f"SafetyStop: {exc}")
                    exceptions["SafetyStop"] += 1
                except Exception as exc:  # the supervisor keeps going; the loop must have stopped first
                    monitor.raised = True
                    reports.add(clock.now(), f"{type(exc).__name__}: {exc}")
                    exceptions[type(exc).__name__] += 1
                runner.settle()
                next_tick += period
                if next_tick < clock.now():
                    next_tick = clock.now()  # after a stall: no catching up
                for f in done:
                    if f.recovered_at is None and clock.now() >= f.end and states[0] in FOLLOWING_STATES:
                        f.recovered_at = clock.now()
            if now >= next_progress:
                if progress is not None:
                    progress(f"{config}: {now:.0f} s simulated, {time.monotonic() - wall0:.0f} s wall, "
                             f"{monitor.unsafe} unsafe ticks")
                if checkpoint is not None:  # the figures so far, over the faults that have had their recovery time
                    settled = [f for f in faults if f.end + RECOVERY_LIMIT < now]
                    checkpoint(_result(config, robot, settled, reports, monitor, loop, watchdog, exceptions,
                                       duration, time.monotonic() - wall0, seed))
                next_progress += 600.0
        if injector.active is not None:
            done.append(injector.active)
            injector.stop(clock.now())
    finally:
        if watchdog is not None:
            watchdog.stop()
        root.removeHandler(reports)
        root.setLevel(root_level)
        try:
            robot.stop_motion()
        finally:
            robot.close()
    wall = time.monotonic() - wall0
    end_t = robot.clock.now()
    # judged: the faults that had their time to recover (a run cut short by --wall-limit leaves the rest out)
    settled = [f for f in faults if f.start <= end_t and (f.end + min(tail, RECOVERY_LIMIT) <= end_t + 1e-6
                                                         or f.recovered_at is not None)]
    r = _result(config, robot, settled, reports, monitor, loop, watchdog, exceptions, duration, wall, seed)
    r["ended_by"] = stopped_by
    return r


def _result(config: str, robot: Any, faults: list[Fault], reports: Reports, monitor: UnsafeMonitor | None,
            loop: Any, watchdog: Any, exceptions: Counter, duration: float, wall: float, seed: int
            ) -> dict[str, Any]:
    per_kind: dict[str, dict[str, Any]] = {}
    for f in faults:
        names = _names_for(f.kind, robot)
        f.reports = [text for t, text in reports.items
                     if f.start - 1e-6 <= t <= f.end + REPORT_GRACE and any(n in text for n in names)]
        k = per_kind.setdefault(f.kind, {"injected": 0, "skipped": 0, "reported": 0, "reported_once": 0,
                                         "reported_exactly_once": 0, "reports": 0, "recovered": 0, "worst_recovery_s": 0.0,
                                         "unsafe_ticks": 0})
        if not f.applicable:
            k["skipped"] += 1
            continue
        k["injected"] += 1
        k["reported"] += bool(f.reports)
        k["reported_once"] += len(set(_kind_of(r) for r in f.reports)) == 1
        k["reported_exactly_once"] += len(f.reports) == 1
        k["reports"] += len(f.reports)
        k["unsafe_ticks"] += f.unsafe_ticks
        if f.recovered_at is not None and f.recovered_at - f.end <= RECOVERY_LIMIT:
            k["recovered"] += 1
            k["worst_recovery_s"] = round(max(k["worst_recovery_s"], f.recovered_at - f.end), 2)
    injected = [f for f in faults if f.applicable]
    return {
        "config": config, "overrides": list(OVERRIDES) + list(PLATFORM_OVERRIDES.get(robot.config.base.type, ())),
        "seed": seed, "sim_time_s": round(robot.clock.now(), 2), "duration_s": duration,
        "wall_time_s": round(wall, 1), "ticks": monitor.ticks if monitor else 0,
        "unsafe_ticks": monitor.unsafe if monitor else None,
        "unsafe_ticks_robot": monitor.unsafe - monitor.firmware_bound if monitor else None,
        "unsafe_ticks_firmware_bound": monitor.firmware_bound if monitor else None,
        "unsafe_by_cause": dict(monitor.by_cause) if monitor else {},
        "faults_injected": len(injected),
        "faults_reported": sum(bool(f.reports) for f in injected),
        "faults_reported_once": sum(len(set(_kind_of(r) for r in f.reports)) == 1 for f in injected),
        "faults_reported_exactly_once": sum(len(f.reports) == 1 for f in injected),
        "faults_recovered": sum(f.recovered_at is not None and f.recovered_at - f.end <= RECOVERY_LIMIT
                                for f in injected),
        "watchdog_fired": getattr(watchdog, "fired", 0), "tick_exceptions": dict(exceptions),
        "emergency_stops": len(loop.stats.stop_reasons), "overruns": loop.stats.overruns,
        "per_kind": per_kind,
        "unrecovered": [{"kind": f.kind, "start": f.start, "end": f.end, "reports": f.reports[:3]}
                        for f in injected if f.recovered_at is None or f.recovered_at - f.end > RECOVERY_LIMIT],
        "unreported": [{"kind": f.kind, "start": f.start, "end": f.end} for f in injected if not f.reports],
    }


def _kind_of(report: str) -> str:
    """A report's kind: its text with the numbers taken out (so '0.61 s' and '0.66 s' are one kind)."""
    return "".join(c for c in report if not (c.isdigit() or c == ".")).split(";")[0]


def verdict(r: dict[str, Any]) -> list[str]:
    """Reasons a platform fails the soak's goal; empty when it passes."""
    bad = []
    if r["unsafe_ticks_robot"]:
        bad.append(f"{r['unsafe_ticks_robot']} unsafe ticks {r['unsafe_by_cause']}")
    if r["faults_reported"] < r["faults_injected"]:
        bad.append(f"{r['faults_injected'] - r['faults_reported']} faults never reported")
    if r["faults_recovered"] < r["faults_injected"]:
        bad.append(f"{r['faults_injected'] - r['faults_recovered']} faults without recovery")
    return bad


HEADER = ("| config | sim s | wall s | ticks | faults | reported | reported once | reported exactly once | recovered "
          "| unsafe ticks | cable-out ticks (firmware watchdog only) | unsafe by cause | stall watchdog stops |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def format_row(r: dict[str, Any]) -> str:
    causes = ", ".join(f"{k}: {v}" for k, v in sorted(r["unsafe_by_cause"].items())) or "-"
    return (f"| {Path(r['config']).name} | {r['sim_time_s']:.0f} | {r['wall_time_s']:.0f} | {r['ticks']} "
            f"| {r['faults_injected']} | {r['faults_reported']} | {r['faults_reported_once']} "
            f"| {r['faults_reported_exactly_once']} | {r['faults_recovered']} "
            f"| {r['unsafe_ticks_robot']} | {r['unsafe_ticks_firmware_bound']} | {causes} | {r['watchdog_fired']} |")


def format_kinds(r: dict[str, Any]) -> str:
    lines = [f"{Path(r['config']).name}: per fault kind (injected / reported / once / exactly once / recovered / "
             "unsafe ticks / worst recovery s)"]
    for kind, k in sorted(r["per_kind"].items()):
        extra = f" ({k['skipped']} not applicable)" if k["skipped"] else ""
        lines.append(f"  {kind:9s} {k['injected']:3d} / {k['reported']:3d} / {k['reported_once']:3d} / "
                     f"{k['reported_exactly_once']:3d} / {k['recovered']:3d} / {k['unsafe_ticks']:4d} / {k['worst_recovery_s']}{extra}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from robot.progress import progress

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="*", help="platform configs (default: every configs/*.yaml)")
    ap.add_argument("--duration", type=float, default=3600.0, help="simulated seconds per config")
    ap.add_argument("--seed", type=int, default=1, help="seed of the fault schedule and the world")
    ap.add_argument("--kinds", default=",".join(KINDS), help=f"comma-separated fault kinds (default {','.join(KINDS)})")
    ap.add_argument("--json", default=None, help="write every result here")
    ap.add_argument("--wall-limit", type=float, default=None, metavar="S",
                    help="end each platform's run after S wall seconds (the figures say how far it got)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR, format="%(levelname)s %(name)s: %(message)s")
    for handler in logging.getLogger().handlers:
        handler.setLevel(logging.ERROR)  # the console shows errors only; soak() lets the warnings reach its monitor
    kinds = tuple(k for k in args.kinds.split(",") if k)
    unknown = set(kinds) - set(KINDS)
    if unknown:
        ap.error(f"--kinds: unknown {sorted(unknown)}, expected some of {','.join(KINDS)}")
    configs = args.configs or sorted(str(p.relative_to(ROOT)) for p in (ROOT / "configs").glob("*.yaml"))
    results, failed = [], False
    def checkpoint(partial: dict[str, Any]) -> None:
        if args.json:
            Path(args.json + ".partial").write_text(json.dumps(results + [partial], indent=1) + "\n")

    with progress(len(configs), "fault_soak", unit="config") as bar:
        for config in configs:
            r = soak(config, args.duration, args.seed, kinds, progress=lambda s: bar.write(s, file=sys.stderr),
                     checkpoint=checkpoint, wall_limit=args.wall_limit)
            results.append(r)
            bad = verdict(r)
            failed |= bool(bad)
            bar.write(f"{config}: {'ok' if not bad else '; '.join(bad)}\n{format_kinds(r)}", file=sys.stdout)
            bar.update(1)
            if args.json:  # after every platform, so a long run keeps what it has
                Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    print("\n" + HEADER)
    for r in results:
        print(format_row(r))
    print(json.dumps([{k: r[k] for k in ("config", "sim_time_s", "wall_time_s", "faults_injected",
                                         "faults_reported", "faults_reported_exactly_once", "faults_recovered", "unsafe_ticks_robot",
                                         "unsafe_ticks_firmware_bound")} for r in results]))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
