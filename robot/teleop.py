"""`robot teleop [CONFIG]`: drive the base gently with the arrow keys, the live sensor readings shown.

Why a dead-man: a terminal sends nothing when a key is released, only
while it is held (auto-repeat). So a key press is a command that lapses:
without a fresh press within `deadman` s (0.25 s, under the 0.3 s the
operator is promised) the base is told to stop. Holding a key keeps it
alive through the terminal's repeat; note most terminals wait 0.25-0.5 s
before repeating, so the first moment of a hold may stutter once.

Safety first: forward motion is refused while a bumper, cliff sensor or
wheel drop is active; Ctrl-C, q, a lost terminal or any error stops the base.
"""

from __future__ import annotations

import math
import os
import select
import sys
import time
from dataclasses import dataclass
from typing import Any, TextIO

from core.types import BaseState

# ANSI/VT100 cursor keys, in normal ("ESC [ A") and application ("ESC O A") mode
KEYS = {b"\x1b[A": "up", b"\x1b[B": "down", b"\x1b[C": "right", b"\x1b[D": "left",
        b"\x1bOA": "up", b"\x1bOB": "down", b"\x1bOC": "right", b"\x1bOD": "left",
        b" ": "stop", b"s": "stop", b"q": "quit", b"\x03": "quit", b"\x04": "quit"}


class KeyParser:
    """Bytes from the terminal in, key names out; anything else is skipped, a split sequence is kept."""

    def __init__(self) -> None:
        self._buf = b""

    def feed(self, data: bytes) -> list[str]:
        self._buf += data
        out: list[str] = []
        while self._buf:
            for seq, name in KEYS.items():
                if self._buf.startswith(seq):
                    out.append(name)
                    self._buf = self._buf[len(seq):]
                    break
            else:
                if any(seq.startswith(self._buf) for seq in KEYS):
                    break  # the rest of a sequence is still on its way
                if self._buf[:1] == b"\x1b" and len(self._buf) >= 2 and self._buf[1:2] in b"[O":
                    # an escape sequence we do not use (F-keys, Home...): skip to its final byte
                    end = next((i for i in range(2, len(self._buf)) if 0x40 <= self._buf[i] <= 0x7E), None)
                    if end is None:
                        break
                    self._buf = self._buf[end + 1:]
                else:
                    self._buf = self._buf[1:]
        return out


@dataclass
class TeleopCommand:
    v: float
    w: float
    reason: str


class Teleop:
    """Key presses and time in, a gentle command out, lapsing after `deadman` s without a press."""

    def __init__(self, speed: float, turn: float, deadman: float = 0.25) -> None:
        self.speed, self.turn, self.deadman = speed, turn, deadman
        self._key: str | None = None
        self._at = -math.inf

    def press(self, key: str, now: float) -> None:
        if key == "stop":
            self._key, self._at = None, -math.inf
        elif key in ("up", "down", "left", "right"):
            self._key, self._at = key, now

    def command(self, now: float, state: BaseState | None = None) -> TeleopCommand:
        if self._key is None or now - self._at > self.deadman:
            return TeleopCommand(0.0, 0.0, "no key held")
        v, w = {"up": (self.speed, 0.0), "down": (-self.speed, 0.0), "left": (0.0, self.turn),
                "right": (0.0, -self.turn)}[self._key]
        if v > 0 and state is not None and (state.bumped or state.cliff or state.wheel_dropped):
            return TeleopCommand(0.0, 0.0, "forward refused: bumper, cliff or wheel drop")
        return TeleopCommand(v, w, self._key)


def readings(state: BaseState, cmd: TeleopCommand) -> str:
    """One status line: the command, odometry, bumpers, ranges, battery."""
    p = state.pose
    rng = " ".join("-" if r.distance is None else f"{r.distance:.2f}" for r in state.ranges) or "-"
    bump = "".join("B" if b else "." for b in state.bumpers) or "-"
    bat = (f"{state.battery_voltage:.1f} V" if state.battery_voltage is not None else
           f"{100 * state.battery_fraction:.0f} %" if state.battery_fraction is not None else "-")
    return (f"cmd v {cmd.v:+.2f} w {cmd.w:+.2f} ({cmd.reason}) | v {state.v:+.2f} m/s w {state.w:+.2f} rad/s | "
            f"x {p.x:+.2f} y {p.y:+.2f} th {math.degrees(p.theta):+5.0f} | bump {bump} | ranges {rng} | bat {bat}")


def teleop(config: str | None, overrides: list[str], speed: float | None = None, turn_deg: float | None = None,
           duration: float | None = None, stdin: Any = None, out: TextIO | None = None) -> int:
    """Drive until q / Ctrl-C (or `duration` s); the base is stopped on every way out."""
    import termios
    import tty

    from robot.assemble import build_robot
    from robot.config import load_config

    out = out or sys.stdout
    fd = (stdin or sys.stdin).fileno()
    cfg = load_config(config, overrides)
    b = cfg.base
    speed = min(speed if speed is not None else 0.15, getattr(b, "max_v", 0.3))
    turn = min(math.radians(turn_deg if turn_deg is not None else 30.0), getattr(b, "max_w", 1.0))
    robot = build_robot(cfg)
    ctl, keys = Teleop(speed, turn), KeyParser()
    period = 1.0 / cfg.loop.rate
    old = termios.tcgetattr(fd) if os.isatty(fd) else None
    lockstep = robot.runner is not None and not robot.runner.realtime
    try:
        if old is not None:
            tty.setcbreak(fd)  # keys one by one, no echo; Ctrl-C still arrives as SIGINT
        robot.open()
        print("arrow keys drive (hold to keep going), space stops, q quits", file=out, flush=True)
        wall0 = time.monotonic()
        clock = robot.clock
        start = next_tick = clock.now()
        while duration is None or next_tick - start < duration:
            # until the next tick is due, take keys as they come (a simulated clock follows the wall clock)
            wait = (wall0 + (next_tick - start) - time.monotonic()) if lockstep else (next_tick - clock.now())
            ready, _, _ = select.select([fd], [], [], max(0.0, wait))
            if ready:
                data = os.read(fd, 64)
                if not data:
                    break  # the terminal went away
                names = keys.feed(data)
                if "quit" in names:
                    break
                for k in names:
                    ctl.press(k, clock.now())
                continue
            if lockstep:
                while clock.now() < next_tick - 1e-9:
                    robot.runner.step()
            elif robot.runner is not None:
                robot.runner.run_until(next_tick)
            now = clock.now()
            state = robot.base.state()
            cmd = ctl.command(now, state)
            robot.base.drive(cmd.v, cmd.w)
            if robot.runner is not None:
                robot.runner.settle()
            out.write("\r\x1b[K" + readings(state, cmd))
            out.flush()
            next_tick = max(next_tick + period, clock.now())
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        robot.stop_motion()
        robot.close()
        if old is not None:
            termios.tcsetattr(fd, termios.TCSADRAIN, old)
        print("\nstopped", file=out, flush=True)


__all__ = ["KeyParser", "Teleop", "TeleopCommand", "teleop", "readings"]
