"""How long `robot` takes to answer `--help` (and a few other argument-only commands), against a bare interpreter.

    .venv/bin/python bench/bench_startup.py [--repeats 15]

Each command runs `--repeats` times as a fresh process (the installed
`robot` entry point next to this interpreter). Printed per command: the
median wall time, the median CPU time of the process (user + system, from
the children's rusage, so other jobs on a busy machine weigh less), and the
ratio of its CPU time to `python -c pass` measured in the same run. The goal
of issue 14 is under 0.3 s wall for `robot --help` and `robot fake X --help`
on the 2-core development machine; tests/robot/test_cli_startup.py checks
the cause (no numpy, OpenCV, pymavlink or fakes imported to parse the
arguments), never the time.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROBOT = Path(sys.executable).with_name("robot")
COMMANDS = [["--help"], ["--version"], ["fake", "visca", "--help"], ["fake", "mavlink-pwm", "--help"],
            ["fake", "p2os", "--help"], ["run", "--help"], ["track", "--help"]]


def measure(cmd: list[str], repeats: int) -> tuple[float, float]:
    """Median wall and median CPU seconds of `cmd` run `repeats` times."""
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args(argv)
    base_wall, base_cpu = measure([sys.executable, "-c", "pass"], args.repeats)
    print(f"{'command':<32}{'wall s':>8}{'cpu s':>8}{'cpu / python':>14}")
    print(f"{'python -c pass':<32}{base_wall:>8.3f}{base_cpu:>8.3f}{1.0:>14.1f}")
    for c in COMMANDS:
        wall, cpu = measure([str(ROBOT), *c], args.repeats)
        print(f"{'robot ' + ' '.join(c):<32}{wall:>8.3f}{cpu:>8.3f}{cpu / base_cpu if base_cpu else float('nan'):>14.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
