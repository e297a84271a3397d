"""`robot drive CONFIG --forward M | --turn DEG [--speed S]`: move the base a set amount by odometry, gently, then stop.

The first thing to run on a new robot after `robot check`: it proves the
wiring, the direction of the motors and the odometry scale before any
behaviour is trusted. It stops on a newly pressed bumper, a cliff, a
wheel drop or a motor stall (a base pushing something it cannot see: a
Pioneer with no bumper ring reports a collision only by its stall bits; on
a base with no bumpers at all, also on a forward ranger closer than
RANGE_STOP, 0.3 m), on Ctrl-C, and when the move takes far longer than it
should; whatever ends the move, the base is commanded to stop before
anything is printed.

Exit status: 0 when the move was completed, 3 when a sensor, Ctrl-C or the
time limit stopped it early, or it ran more than 5 % (and 2 cm or 2 deg) past the goal (with the reason on standard error), 2 for an
error the CLI reports (bad port, lost device).
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
import threading
from dataclasses import dataclass, field
from typing import Any, TextIO

from core.errors import ConfigError, RobotError
from core.types import BaseState, Pose2D
from robot.assemble import Robot, build_robot
from robot.config import load_config
from robot.sensors import declared_sensors, silent_sensors
from robot.sim import wait_on

log = logging.getLogger(__name__)

DEFAULT_SPEED = 0.1  # m/s: gentle enough to catch by hand
DEFAULT_TURN_RATE = 20.0  # deg/s
RATE = 20.0  # Hz: how often odometry is checked and the command refreshed
TOLERANCE_M = 0.003  # m: close enough to the goal to stop
TOLERANCE_RAD = math.radians(0.4)
MIN_FRACTION = 0.15  # of the set speed: the slowest the approach goes, above a real base's dead band
RANGE_STOP = 0.3  # m: bases without bumpers stop when a ranger facing the motion sees something this close
RANGE_CONE = math.radians(35.0)  # rad either side of the direction of motion
STARTUP = 0.3  # s: for the first reports to arrive before the start pose is taken
SETTLE = 0.5  # s: after the stop, for the base to come to rest before the end pose is taken
OVERSHOOT_FRACTION = 0.05  # of the move: further past the goal than this (and than the floors below) is a failure
OVERSHOOT_M = 0.02
OVERSHOOT_RAD = math.radians(2.0)


@dataclass
class DriveResult:
    """What a bench move did, from the base's own odometry."""

    start: BaseState
    end: BaseState
    done: bool
    why: str
    bumps: int = 0
    cliffs: int = 0
    wheel_drops: int = 0
    stalls: int = 0
    min_range: float | None = None
    turn: float | None = None  # accumulated heading change of a turn (rad), unwrapped
    events: list[str] = field(default_factory=list)
    last_event: str = ""

    @property
    def distance(self) -> float:
        """Straight-line distance (m) between the start and end poses."""
        return self.start.pose.distance_to(self.end.pose)

    @property
    def turned(self) -> float:
        """Heading change (rad, + counter-clockwise): for a turn, accumulated over the move, so a full turn
        reads 2 pi and 182 deg reads +182, not -178; otherwise start to end, wrapped to (-pi, pi]."""
        if self.turn is not None:
            return self.turn
        return _wrap(self.end.pose.theta - self.start.pose.theta)


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def drive(args: argparse.Namespace, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """The CLI entry: build the robot from args.config/args.overrides, make the move, print what happened."""
    out, err = out or sys.stdout, err or sys.stderr
    forward = args.forward is not None
    amount = args.forward if forward else args.turn
    if amount is None or not math.isfinite(amount) or amount == 0:
        raise ConfigError(f"--{'forward' if forward else 'turn'}: {amount} is not a move, expected a non-zero number "
                          f"of {'metres' if forward else 'degrees'}")
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        raise ConfigError(f"--speed: {args.speed} must be a positive number of {'m/s' if forward else 'deg/s'}")
    cfg = load_config(args.config, args.overrides)
    robot = build_robot(cfg)
    stop_flag = threading.Event()
    opening = [True]

    def on_signal(_signum: int, _frame: Any) -> None:
        stop_flag.set()
        if opening[0]:  # a handshake can run for seconds: give up opening at once
            raise KeyboardInterrupt

    old = {}
    if threading.current_thread() is threading.main_thread():
        old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        robot.open()
        opening[0] = False
        if not getattr(args, "no_sensors", False):
            _require_sensors(robot)
        res = move(robot, forward, amount, args.speed, stop_flag)
    finally:
        robot.close()
        for s, h in old.items():
            signal.signal(s, h)
    report(res, out)
    if not res.done:
        print(f"drive {res.why}; the base was stopped", file=err)
    if res.done:
        return 0
    # Ctrl-C / SIGTERM ends every command with 130 (the exit table), also in the middle of a move
    return 130 if stop_flag.is_set() else 3


def report(res: DriveResult, out: TextIO) -> None:
    """Start and end pose, distance and turn, and the sensors seen on the way."""
    print(f"start pose: {pose_text(res.start.pose)}", file=out)
    print(f"end pose:   {pose_text(res.end.pose)}", file=out)
    print(f"travelled {res.distance:.3f} m, turned {math.degrees(res.turned):+.1f} deg "
          f"({'reached' if res.done else res.why})", file=out)
    battery = "" if res.end.battery_voltage is None else f", battery {res.end.battery_voltage:.1f} V"
    closest = "none" if res.min_range is None else f"{res.min_range:.3f} m"
    stalls = f", motor stalls {res.stalls}" if res.stalls else ""
    print(f"sensors seen: bumps {res.bumps}, cliffs {res.cliffs}, wheel drops {res.wheel_drops}{stalls}, "
          f"closest range {closest}{battery}", file=out)
    for e in res.events:
        print(f"  {e}", file=out)
    if res.end.pose_source != "odometry":
        print(f"note: this base's pose is {res.end.pose_source} (no wheel encoders): the distance is what was "
              "commanded, not measured; check it with a tape measure", file=out)


SENSOR_WAIT = 3.0  # s on the robot's clock for every declared obstacle sensor's first reading (as robot check)


def _require_sensors(robot: Robot) -> None:
    """Refuse to move while a declared obstacle sensor is silent: it may be the base's only stop."""
    cfg = robot.config.base
    if not declared_sensors(cfg):
        return
    t0 = robot.clock.now()

    def silent() -> list[str]:
        st = robot.base.state()
        return silent_sensors(cfg, st) if st.timestamp >= t0 else [n for n, _ in declared_sensors(cfg)]

    wait_on(robot.clock, robot.runner, SENSOR_WAIT, lambda: not silent())
    missing = silent()
    if missing:
        raise RobotError(f"robot drive: refusing to move: {', '.join(missing)} declared but never reported within "
                         f"{SENSOR_WAIT:.0f} s, so nothing would stop the base before an obstacle; check the wiring "
                         "(robot check shows every sensor), or pass --no-sensors to move without them")


def move(robot: Robot, forward: bool, amount: float, speed: float | None = None,
         stop_flag: threading.Event | None = None) -> DriveResult:
    """Drive an opened robot `amount` metres forward (negative: back) or degrees left (negative: right).

    `speed` is m/s or deg/s (default DEFAULT_SPEED / DEFAULT_TURN_RATE),
    clipped to the base's limits. Progress is measured along the start
    heading (forward) or by accumulated heading change (turn), from the
    base's odometry. The base is stopped before this returns or raises.
    """
    clock, base, runner = robot.clock, robot.base, robot.runner
    stop_flag = stop_flag or threading.Event()
    lim = base.limits
    if forward:
        rate = min(speed if speed is not None else DEFAULT_SPEED, lim.max_v)
        goal = float(amount)
    else:
        rate = min(math.radians(speed if speed is not None else DEFAULT_TURN_RATE), lim.max_w)
        goal = math.radians(amount)
    wait_on(clock, runner, STARTUP)
    start = base.state()
    res = DriveResult(start, start, False, "")
    if start.cliff or start.wheel_dropped or (start.bumped and not (forward and goal < 0)):
        res.why = ("refused: " + _sensor_text(start) + " before the move; clear it first"
                   + ("" if not start.bumped else " (a bumped base may back off with a negative --forward)"))
        return res
    expected = abs(goal) / rate
    t0 = clock.now()
    c, s = math.cos(start.pose.theta), math.sin(start.pose.theta)
    progress, last_theta = 0.0, start.pose.theta
    period = 1.0 / RATE
    try:
        while True:
            st = base.state()
            _note(st, start, res)
            if forward:
                progress = (st.pose.x - start.pose.x) * c + (st.pose.y - start.pose.y) * s
            else:
                progress += _wrap(st.pose.theta - last_theta)
                last_theta = st.pose.theta
            remaining = goal - progress
            if abs(remaining) <= (TOLERANCE_M if forward else TOLERANCE_RAD) or remaining * goal < 0:
                res.done, res.why = True, "reached"
                break
            hit = _sensor_text(st, start)
            if not hit and forward and not st.bumpers:
                hit = _range_stop(st, goal > 0)
            if hit:
                res.why = f"stopped: {hit} after {abs(progress) if forward else math.degrees(abs(progress)):.3f}" \
                          f"{' m' if forward else ' deg'} of {abs(amount):g}{' m' if forward else ' deg'}"
                break
            if stop_flag.is_set():
                res.why = "interrupted (Ctrl-C)"
                break
            if clock.now() - t0 > 3 * expected + 5.0:
                res.why = (f"stopped: took over {3 * expected + 5.0:.0f} s (is the base moving? are the motors "
                           "enabled? is the odometry reporting?)")
                break
            # slow down over the last part so the base does not overshoot
            cmd = math.copysign(max(rate * MIN_FRACTION, min(rate, abs(remaining) * 2.0)), remaining)
            base.drive(cmd, 0.0) if forward else base.drive(0.0, cmd)
            wait_on(clock, runner, period)
    finally:
        base.stop()
    wait_on(clock, runner, SETTLE)
    res.end = base.state()
    _note(res.end, start, res)
    if not forward:
        res.turn = progress + _wrap(res.end.pose.theta - last_theta)  # and what it turned while settling
    if res.done:
        # passing the goal stopped the move, but a base that ran well past it did not do what was asked
        # (a board that drives several times faster than commanded); its odometry says by how much
        final = ((res.end.pose.x - start.pose.x) * c + (res.end.pose.y - start.pose.y) * s) if forward else res.turn
        over = abs(final) - abs(goal)
        if over > max(OVERSHOOT_FRACTION * abs(goal), OVERSHOOT_M if forward else OVERSHOOT_RAD):
            unit, k = (" m", 1.0) if forward else (" deg", math.degrees(1.0))
            res.done = False
            res.why = (f"overshot: {abs(final) * k:.3f}{unit} for {abs(goal) * k:g}{unit} asked (is the base "
                       "faster than commanded? check its speed scale)")
    return res


def _sensor_text(st: BaseState, start: BaseState | None = None) -> str:
    """Why the move must stop now (empty if it need not): a bumper pressed (since `start`), a cliff, a wheel drop."""
    before = start.bumpers if start is not None else ()
    new_bumps = [i for i, b in enumerate(st.bumpers) if b and not (i < len(before) and before[i])]
    parts = []
    if new_bumps:
        parts.append(f"bumper {', '.join(bumper_name(i, len(st.bumpers)) for i in new_bumps)} pressed")
    if st.cliff:
        parts.append(f"cliff sensor {', '.join(str(i) for i, c in enumerate(st.cliffs) if c)} sees no floor")
    if st.wheel_dropped:
        parts.append(f"wheel drop {', '.join(str(i) for i, w in enumerate(st.wheel_drops) if w)}")
    if any(st.stalled) and not st.bumped:  # a pressed bumper already says why (a P2OS bump-stall)
        parts.append(f"motor stall ({stall_name(st.stalled)}): the base is pushing against something")
    return "; ".join(parts)


def stall_name(stalled: tuple[bool, ...]) -> str:
    """Which motors stalled, by side where the base has two (Pioneer, Kobuki: left, right)."""
    if len(stalled) == 2:
        return " and ".join(side for side, s in zip(("left", "right"), stalled) if s) + " wheel"
    return "motor " + ", ".join(str(i) for i, s in enumerate(stalled) if s)


def bumper_name(i: int, n: int) -> str:
    """A bumper by its index and where it sits, in the platforms' documented orders (Kobuki, Pioneer front/rear ring)."""
    if n == 3:
        return f"{i} ({('left', 'centre', 'right')[i]})"
    if n == 10:
        return f"{i} ({'front' if i < 5 else 'rear'} {i % 5 + 1} of 5)"
    return str(i)


def _range_stop(st: BaseState, ahead: bool) -> str:
    """For bases without bumpers: a ranger facing the direction of motion that sees something too close."""
    heading = 0.0 if ahead else math.pi
    for i, r in enumerate(st.ranges):
        if r.distance is not None and r.distance <= RANGE_STOP and abs(_wrap(r.angle - heading)) <= RANGE_CONE:
            return f"range sensor {i} sees an obstacle {r.distance:.2f} m {'ahead' if ahead else 'behind'}"
    return ""


def _note(st: BaseState, start: BaseState, res: DriveResult) -> None:
    """Count the reports with a bumper/cliff/wheel drop active, log each change of them, keep the closest range."""
    res.bumps += int(st.bumped)
    res.cliffs += int(st.cliff)
    res.wheel_drops += int(st.wheel_dropped)
    res.stalls += int(any(st.stalled))
    text = _sensor_text(st, start)
    if text != res.last_event:
        res.last_event = text
        if text and len(res.events) < 10:
            res.events.append(f"{text} at {pose_text(st.pose)}")
    for r in st.ranges:
        if r.distance is not None and (res.min_range is None or r.distance < res.min_range):
            res.min_range = r.distance


def pose_text(p: Pose2D) -> str:
    """A pose as printed by `robot drive` (m, deg)."""
    return f"x {p.x:+.3f} m, y {p.y:+.3f} m, theta {math.degrees(p.theta):+.1f} deg"
