"""Bounds on every number the `robot` command line takes, and the output files it will write.

argparse's `type=float` takes `nan`, `inf` and `-5` for a duration, and
`type=int` takes 99999 for a TCP port; each then failed deep inside a run with
a traceback (OverflowError, ZeroDivisionError). Here every numeric option is
given a checked type, so a bad value is refused at once with its option's
name and the accepted range; and every file a command will write is checked
writable before the (possibly long) run starts, so results are never lost
at the end to a missing folder.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from core.errors import ConfigError


@dataclass(frozen=True)
class Bound:
    """An inclusive or exclusive range for one option; None means unbounded on that side."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    what: str = ""

    def text(self) -> str:
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        return " and ".join(parts) if parts else "finite"

    def ok(self, v: float) -> bool:
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        if self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi):
            return False
        return True


POSITIVE = Bound(0.0, lo_open=True)
NONNEG = Bound(0.0)
PORT = Bound(0, 65535, what="a port number (0: any free port)")
SYSID = Bound(1, 255, what="a MAVLink system id")
COUNT = Bound(1)

# Option dest -> its range, for every subcommand (a (command, dest) entry wins over a plain dest).
BOUNDS: dict[str | tuple[str, str], Bound] = {
    "tcp": PORT, "udp": PORT,
    "seed": NONNEG,
    "duration": POSITIVE, "timeout": POSITIVE, "watchdog": POSITIVE, "override_timeout": POSITIVE,
    "fps": POSITIVE, "battery": POSITIVE, "speed": POSITIVE,
    "hfov": Bound(0.0, 180.0, lo_open=True, hi_open=True, what="degrees"),
    "random": COUNT, "jobs": COUNT, "max_frames": COUNT,
    "sysid": SYSID, "gcs_sysid": SYSID,
    "stream_hz": NONNEG, "prearm_time": NONNEG, "buffer_full": NONNEG,
    ("teleop", "turn"): POSITIVE,
}


def checked(base: Callable[[str], float], bound: Bound | None) -> Callable[[str], float]:
    """An argparse type: `base` (int or float) that is finite and inside `bound`."""
    kind = "an integer" if base is int else "a number"

    def convert(text: str) -> float:
        try:
            v = base(text)
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}") from None
        if isinstance(v, float) and not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r}: expected a finite number")
        if bound is not None and not bound.ok(v):
            what = f" ({bound.what})" if bound.what else ""
            raise argparse.ArgumentTypeError(f"{text!r} is out of range: expected {kind} {bound.text()}{what}")
        return v

    convert.__name__ = base.__name__  # argparse names the type in its messages
    return convert


def bound_numbers(parser: argparse.ArgumentParser, command: str = "") -> None:
    """Replace every int/float option type under `parser` (recursively) with a checked one."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                bound_numbers(sub, name if not command else command)
            continue
        if action.type in (int, float):
            bound = BOUNDS.get((command, action.dest), BOUNDS.get(action.dest))
            action.type = checked(action.type, bound)


def check_writable(option: str, path: str | None) -> None:
    """Refuse, before any work, an output file that cannot be created: its folder missing or read-only."""
    if not path or path == "-":
        return
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{option} {path}: is a folder, expected a file name")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"{option} {path}: the folder {folder} does not exist; create it or choose another path")
    if not os.access(folder, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ConfigError(f"{option} {path}: not writable; choose a path you can write")


# (command, argparse dest, option as typed) of every file a command writes.
OUTPUTS = [
    ("*", "log_file", "--log-file"),
    ("run", "summary_json", "--summary-json"), ("run", "record", "--record"),
    ("replay", "summary_json", "--summary-json"),
    ("scenarios", "json", "--json"),
    ("track", "out", "--out"), ("track", "annotate", "--annotate"),
    ("overhead", "record", "--record"), ("overhead", "csv", "--csv"), ("overhead", "jsonl", "--jsonl"),
    ("overhead", "truth", "--truth"),
    ("states", "out", "--out"), ("snapshot", "out", "--out"), ("plot", "out", "--out"),
]


def check_outputs(args: argparse.Namespace) -> None:
    """Every output file of this command checked writable (see `check_writable`)."""
    for command, dest, option in OUTPUTS:
        if command in ("*", args.command):
            check_writable(option, getattr(args, dest, None))
