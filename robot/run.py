"""`robot run`: assemble, open, tick until the scenario ends (or Ctrl-C, or a safety stop), summarise.

Whatever ends the run, the base is stopped before anything is reported.
"""

from __future__ import annotations

import json
import logging
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, TextIO

from core.errors import ConfigError, RobotError, SafetyStop, StopReason
from robot.assemble import Robot, build_robot
from robot.config import RobotConfig
from robot.loop import StallWatchdog
from robot.metrics import Metrics, StopLatency, format_summary
from robot.status import StatusLine

log = logging.getLogger(__name__)


class _Interrupt:
    """SIGINT/SIGTERM set a flag the loop checks each tick; a second Ctrl-C raises at once."""

    def __init__(self) -> None:
        self.flag = threading.Event()
        self.signal_name = ""
        self.reason = StopReason.INTERRUPT
        self.opening = False  # while devices open (a handshake can take seconds), a signal raises at once
        self._old: dict[int, Any] = {}

    def __enter__(self) -> "_Interrupt":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: Any) -> None:
        if self.flag.is_set():
            raise KeyboardInterrupt
        self.signal_name = signal.Signals(signum).name
        self.reason = StopReason.INTERRUPT if signum == signal.SIGINT else StopReason.SIGNAL
        self.flag.set()
        if self.opening:
            raise KeyboardInterrupt

    def __exit__(self, *exc: Any) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _truth_fn(robot: Robot):
    world = robot.world
    if world is None or not getattr(world, "targets", None):
        return None

    def truth(_now: float):
        return world.range_bearing(0)

    return truth


def run(cfg: RobotConfig, world_file: str | None = None, seed: int | None = None, duration: float | None = None,
        summary_json: str | None = None, realtime: bool | None = None, out: TextIO | None = None,
        status_stream: TextIO | None = None, status: bool | None = None, record: str | None = None,
        view: str | None = None, record_format: str = "png",
        attach: Callable[[Robot], None] | None = None) -> tuple[int, dict[str, Any]]:
    """Run a robot; returns (exit code, summary). Exit 0 when the scenario ran its course or was interrupted by the user.

    `attach(robot)` is called with the assembled robot before it opens: a
    test hangs what lives beside the robot in its world on the simulation's
    steps (the camera network's simulated cameras, tests/network/test_robot_run.py).
    """
    out = out or sys.stdout
    status_stream = status_stream or sys.stderr
    robot = build_robot(cfg, world_file, seed)
    if attach is not None:
        attach(robot)
    spec = getattr(robot, "world_spec", None)
    if duration is None:
        duration = cfg.sim.duration if cfg.sim.duration is not None else (spec.duration if spec is not None else None)
    metrics = Metrics(getattr(cfg.behaviour, "distance", 1.0), cfg.summary.tolerance, _truth_fn(robot))
    wall0 = time.monotonic()
    sim_t0 = [0.0]

    def factor() -> float | None:
        if robot.runner is None:
            return None
        wall = time.monotonic() - wall0
        return (robot.clock.now() - sim_t0[0]) / wall if wall > 0 else None

    line = StatusLine(status_stream, factor, enabled=status)
    line.attach_log()
    exit_code, reason = 0, "duration"
    observers: list[Any] = [metrics, line]
    stops = None
    obstacle_cfg = getattr(cfg.behaviour, "obstacle", None)
    if robot.runner is not None and obstacle_cfg is not None:
        stops = StopLatency(robot.world, obstacle_cfg.stop_distance, obstacle_cfg.cone_deg)
        robot.runner.observers.append(stops.on_step)
        observers.append(stops.on_tick)
    loop = robot.make_loop(observers)
    from robot.operator import attach  # --record / --view observers (robot/operator.py)
    close_operator = attach(robot, loop, record, view, record_format)
    watchdog = None
    with _Interrupt() as intr:
        try:
            intr.opening = True
            robot.open()
            intr.opening = False
            # times in the summary: simulated time since the world started (so they line up with the
            # world file's scripted events); on a real robot, since the run started
            sim_t0[0] = 0.0 if robot.runner is not None else robot.clock.now()
            if robot.runner is not None:
                metrics.start = 0.0
            log.info("%s running (%s)", cfg.name, "simulated" if robot.runner is not None else "hardware")
            if robot.runner is not None:
                reason = _run_sim(robot, loop, duration, intr, bool(cfg.sim.realtime if realtime is None else realtime))
            else:
                watchdog = StallWatchdog(loop, cfg.loop.stall_timeout).start()
                reason = _run_real(robot, loop, duration, intr)
        except SafetyStop as exc:
            _stop_once(loop, robot, exc)
            reason, exit_code = exc.reason.value, 3
            _say(f"safety stop: {exc}", status_stream, line)
        except KeyboardInterrupt as exc:
            _stop_once(loop, robot, exc)
            reason = "interrupted"
        except RobotError as exc:
            _stop_once(loop, robot, exc)
            reason, exit_code = f"error: {exc}", 2
            _say(f"error: {exc}", status_stream, line)
        except Exception as exc:
            _stop_once(loop, robot, exc)
            reason, exit_code = f"error: {type(exc).__name__}: {exc}", 2
            log.exception("run failed")
            print(f"error: {type(exc).__name__}: {exc}", file=status_stream)
        finally:
            if watchdog is not None:
                watchdog.stop()
            halted = _settle_after_stop(robot) if exit_code not in (0, 130) else None
            clock_end = robot.clock.now()  # before close(), which may take a while on real ports
            robot.close()
            close_operator()
            line.close()
    if reason == "interrupted":
        exit_code = 130
        line.clear()
        print(f"interrupted ({intr.signal_name or 'SIGINT'}): the base was stopped", file=status_stream)
    metrics.finish(reason)
    wall = time.monotonic() - wall0
    extra: dict[str, Any] = {
        "sim_time_s": round(clock_end - sim_t0[0], 4) if robot.runner is not None else None,
        "wall_time_s": round(wall, 3),
        "config": cfg.source,
        "platform": cfg.name,
        "frames_processed": loop.stats.frames_processed,
        "mean_tick_ms": round(1000 * loop.stats.compute_total_s / loop.stats.ticks, 3) if loop.stats.ticks else None,
        "worst_tick_ms": round(1000 * loop.stats.worst_compute_s, 3),
    }
    if exit_code not in (0, 130) and robot.runner is not None and not robot.runner.realtime:
        extra["halted_after_s"] = halted
    extra["emergency_stops"] = [{"time": round(t - sim_t0[0], 4), "reason": r, "code": c.value}
                                for t, r, c in zip(loop.stats.stop_times, loop.stats.stop_reasons,
                                                   loop.stats.stop_codes)]
    if stops is not None:
        extra["stop_latency_s"] = stops.worst
        extra["obstacle_stops"] = len(stops.latencies)
    changes = getattr(robot.behaviour, "changes", None)
    if changes is not None:
        extra["state_changes"] = [{"time": round(c.time - sim_t0[0], 3), "from": c.source, "to": c.dest,
                                   "reason": c.reason} for c in changes]
    network = getattr(robot.behaviour, "summary", None)
    if network is not None:
        extra["network"] = network()
    if robot.runner is not None:
        extra["time_factor"] = round(extra["sim_time_s"] / wall, 2) if wall > 0 else None
        extra["seed"] = seed if seed is not None else (cfg.sim.seed if cfg.sim.seed is not None else spec.seed)
        extra["world"] = str(cfg.world_path(world_file))
    summary = metrics.summary(loop.stats.ticks, loop.stats.overruns, extra)
    print(format_summary(summary), file=out)
    if summary_json:
        Path(summary_json).write_text(json.dumps(summary, indent=2) + "\n")
    return exit_code, summary


def _say(text: str, stream: TextIO, line: StatusLine) -> None:
    """One message, once: printed on `stream`, and logged only where the log does not already reach that stream."""
    line.clear()
    print(text, file=stream)
    if not any(getattr(h, "stream", None) is stream for h in logging.getLogger().handlers):
        log.error("%s", text)


def _stop_once(loop, robot: Robot, exc: BaseException) -> None:
    """Stop the motors first (recorded with the time), unless the loop already did for this very reason."""
    if loop.stats.stop_reasons and loop._now == robot.clock.now():
        robot.stop_motion()  # the loop stopped in this tick; stop again in case that stop was lost
        return
    if isinstance(exc, SafetyStop):
        code = exc.reason
    elif isinstance(exc, KeyboardInterrupt):
        code = StopReason.INTERRUPT
    else:
        code = StopReason.EXCEPTION
    loop.emergency_stop(code, f"{type(exc).__name__}: {exc}" if str(exc) else "", robot.clock.now())


def _interrupted(loop, robot: Robot, intr: _Interrupt) -> str:
    """Ctrl-C or SIGTERM seen between ticks: stop first (recorded), then end the run."""
    loop.emergency_stop(intr.reason, intr.signal_name, robot.clock.now())
    return "interrupted"


def _settle_after_stop(robot: Robot, limit: float = 5.0) -> float | None:
    """In simulation, let the world run on after a stop until the body is still: how long it took (s).

    With a working link the stop halts it within the acceleration limits; with
    the cable pulled only the firmware's own watchdog can. None: still moving
    after `limit` s.
    """
    if robot.runner is None or robot.world is None or robot.runner.realtime:
        return None
    body = robot.world.body
    t0 = robot.clock.now()
    step = robot.runner.step
    while robot.clock.now() - t0 < limit:
        if abs(body.v) < 1e-3 and abs(body.w) < 1e-3:
            return round(robot.clock.now() - t0, 3)
        try:
            step()
        except Exception as exc:  # a dead driver may raise while polled; the body's motion is what matters
            log.debug("after the stop: %s", exc)
            step = robot.runner.pump
    return None


def _run_sim(robot: Robot, loop, duration: float | None, intr: _Interrupt, realtime: bool) -> str:
    runner, clock = robot.runner, robot.clock
    if runner.realtime:  # real hardware in the mix: ticks paced on the real clock, the world stepped between
        watchdog = StallWatchdog(loop, robot.config.loop.stall_timeout).start()
        try:
            return _run_real(robot, loop, duration, intr)
        finally:
            watchdog.stop()
    period = loop.limits.period
    start = clock.now()
    end = start + (duration if duration is not None else float("inf"))
    next_tick = start
    wall0 = time.monotonic()
    eps = runner.step_s * 1e-6
    while clock.now() < end - eps:
        if intr.flag.is_set():
            return _interrupted(loop, robot, intr)
        now = runner.step()
        if now >= next_tick - eps and next_tick < end - eps:
            loop.tick(now)
            runner.settle()
            next_tick += period
        if realtime:
            lag = (now - start) - (time.monotonic() - wall0)
            if lag > 0:
                time.sleep(lag)
    return "duration"


def _run_real(robot: Robot, loop, duration: float | None, intr: _Interrupt) -> str:
    clock = robot.clock
    period = loop.limits.period
    start = clock.now()
    next_tick = start
    while duration is None or clock.now() - start < duration:
        if intr.flag.is_set():
            return _interrupted(loop, robot, intr)
        loop.tick(clock.now())
        if robot.runner is not None:
            robot.runner.settle()  # the tick's commands reach the fakes before their next step
        next_tick += period
        now = clock.now()
        if next_tick < now:  # overran: start the next tick now, do not try to catch up
            next_tick = now
        if robot.runner is not None:
            robot.runner.run_until(next_tick)  # simulated devices step in real time until the tick is due
        else:
            clock.sleep_until(next_tick)
    return "duration"


__all__ = ["run", "ConfigError"]
