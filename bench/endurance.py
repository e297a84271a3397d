"""Endurance: one hour of simulated time per platform config, checking that the robot keeps following and
that resident memory stays flat after warm-up.

Each config runs in its own child process (this script with ``--child``) so
that its peak resident memory is that of one whole run and nothing else:
the child calls `robot.run.run`, the same function `robot run` calls, with
one extra loop observer that samples VmRSS (from /proc/self/status), the
number of live Python objects and the follow state every simulated minute.
The parent collects the child's peak RSS with os.wait4. Optionally
(``--robot-run-peak S``) a real ``robot run CONFIG --duration S`` process is
also measured, to show the child is representative of the command.

    .venv/bin/python bench/endurance.py                      # every configs/*.yaml, one hour each
    .venv/bin/python bench/endurance.py configs/kobuki.yaml --duration 600

Exit status 0 when every run ended by duration, grew under the RSS limit
after warm-up and was still following at the end; 1 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

RSS_GROWTH_LIMIT_MB = 10.0  # issue 6 point 5: "resident memory grows by under 10 MB after warm-up"
FOLLOWING_STATES = ("follow", "centre")  # the states in which the robot holds the target


def rss_kb() -> int:
    """Current resident set size of this process in kB (VmRSS), 0 where /proc is missing."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def type_census() -> Counter:
    """Live objects by type name: compared between warm-up and the end, it names what accumulates."""
    return Counter(type(o).__name__ for o in gc.get_objects())


@dataclass
class Sample:
    sim_t: float
    rss_kb: int
    objects: int
    follow_share: float  # share of this interval's ticks spent in a following state
    seen_share: float  # share of this interval's ticks with a followed target in the percept
    state: str


@dataclass
class MemorySampler:
    """Loop observer: every `interval` simulated seconds, one Sample; a type census at warm-up and at the end."""

    interval: float = 60.0
    warmup: float = 120.0
    samples: list[Sample] = field(default_factory=list)
    warm_census: Counter | None = None
    warm_rss_kb: int | None = None
    ticks: int = 0
    last_record: Any = None
    on_sample: Callable[[], None] | None = None  # run before each sample (e.g. trimming fake records)
    _t0: float | None = None
    _next: float = 0.0
    _n: int = 0
    _follow: int = 0
    _seen: int = 0

    def __call__(self, rec: Any) -> None:
        now = rec.now
        if self._t0 is None:
            self._t0, self._next = now, now + self.interval
        self.ticks += 1
        self.last_record = rec
        self._n += 1
        self._follow += rec.state_name in FOLLOWING_STATES
        self._seen += rec.percept is not None and rec.percept.followed is not None
        if now + 1e-9 >= self._next:
            self.take(now, rec.state_name)
            self._next += self.interval

    def take(self, now: float, state: str) -> None:
        if self.on_sample is not None:
            self.on_sample()
        t = now - (self._t0 or 0.0)
        n = max(self._n, 1)
        self.samples.append(Sample(round(t, 3), rss_kb(), len(gc.get_objects()), round(self._follow / n, 4),
                                   round(self._seen / n, 4), state))
        self._n = self._follow = self._seen = 0
        if self.warm_census is None and t + 1e-9 >= self.warmup:
            gc.collect()
            self.warm_rss_kb = rss_kb()
            self.warm_census = type_census()


@contextlib.contextmanager
def observing(observer: Callable[[Any], None]) -> Iterator[list]:
    """Make `robot.run.run` add `observer` to the loop it builds; yields the robots built meanwhile.

    run() takes no observers, so its module-level build_robot is wrapped for
    the duration and each robot's make_loop appends ours (from the outside:
    no change to robot/).
    """
    import robot.run as rr

    built: list = []
    original = rr.build_robot

    def build(*args: Any, **kwargs: Any):
        robot = original(*args, **kwargs)
        make_loop = robot.make_loop
        def make(observers=None):
            loop = make_loop(list(observers or []) + [observer])
            robot.bench_loop = loop  # so the run's Metrics (an observer) can be measured afterwards
            return loop

        robot.make_loop = make
        built.append(robot)
        return robot

    rr.build_robot = build
    try:
        yield built
    finally:
        rr.build_robot = original


def trim_fake_records(robot: Any, keep: int) -> int:
    """Cut each byte-level fake's `received` record (kept for tests to assert on) to its newest `keep` entries.

    The fakes are the simulation's side, not the robot's: with this the run
    measures the robot's own memory. Returns how many records were dropped.
    """
    dropped = 0
    for link in getattr(robot.runner, "links", []) if robot is not None else []:
        rec = getattr(getattr(link, "core", None), "received", None)
        if rec is None or len(rec) <= keep:
            continue
        n = len(rec) - keep
        if isinstance(rec, list):
            del rec[:n]
        else:  # a deque
            for _ in range(n):
                rec.popleft()
        dropped += n
    return dropped


def run_one(config: str, duration: float, interval: float = 60.0, warmup: float = 120.0,
            seed: int | None = None, overrides: tuple[str, ...] = ("fake=true",),
            bound_fake_records: int | None = None) -> dict[str, Any]:
    """One in-process run of `config` for `duration` simulated seconds; the figures endurance reports.

    `bound_fake_records`: trim the fakes' own records to this many at every sample (see trim_fake_records).
    """
    from robot.config import load_config
    from robot.run import run

    cfg = load_config(config, list(overrides))
    sampler = MemorySampler(interval=interval, warmup=warmup)
    dropped = [0]
    gc.collect()
    rss_start = rss_kb()
    with observing(sampler) as robots:
        if bound_fake_records is not None:
            def trim() -> None:
                dropped[0] += trim_fake_records(robots[0] if robots else None, bound_fake_records)
            sampler.on_sample = trim
        code, summary = run(cfg, seed=seed, duration=duration, out=io.StringIO(), status=False)
    end_state = sampler.last_record.state_name if sampler.last_record is not None else None
    gc.collect()
    end_census = type_census()
    rss_after = rss_kb()
    # growth: the last sample taken while running (devices open, buffers live) against the warm-up sample
    after_warm = [s.rss_kb for s in sampler.samples if s.sim_t + 1e-9 >= warmup]
    rss_end = sampler.samples[-1].rss_kb if sampler.samples else rss_after
    growth = None if sampler.warm_rss_kb is None else (rss_end - sampler.warm_rss_kb) / 1024.0
    grown_types = []
    if sampler.warm_census is not None:
        diff = end_census.copy()
        diff.subtract(sampler.warm_census)
        grown_types = [(k, v) for k, v in diff.most_common(8) if v > 0]
    robot = robots[0] if robots else None
    lists = _list_sizes(robot) if robot is not None else {}
    return {
        "config": config, "exit_code": code, "summary": summary, "end_state": end_state,
        "rss_start_mb": round(rss_start / 1024, 1),
        "rss_warm_mb": None if sampler.warm_rss_kb is None else round(sampler.warm_rss_kb / 1024, 1),
        "rss_end_mb": round(rss_end / 1024, 1),
        "rss_max_after_warm_mb": round(max(after_warm) / 1024, 1) if after_warm else None,
        "rss_after_run_mb": round(rss_after / 1024, 1),
        "rss_growth_mb": None if growth is None else round(growth, 2),
        "grown_types": grown_types, "list_sizes": lists,
        "bound_fake_records": bound_fake_records, "fake_records_dropped": dropped[0],
        "samples": [s.__dict__ for s in sampler.samples],
    }


def _list_sizes(robot: Any) -> dict[str, int]:
    """Lengths of the per-run lists that grow by design, to tell them from a leak."""
    out: dict[str, int] = {}
    changes = getattr(robot.behaviour, "changes", None)
    if changes is not None:
        out["behaviour.changes"] = len(changes)
    tracks = getattr(robot.perception, "tracks", None)
    if isinstance(tracks, list):
        out["perception.tracks"] = len(tracks)
    loop = getattr(robot, "bench_loop", None)
    for obs in getattr(loop, "observers", []):
        for name in ("distance_errors", "bearing_errors"):  # floats: not in gc's census, so counted here
            values = getattr(obs, name, None)
            if isinstance(values, list):
                out[f"{type(obs).__name__}.{name}"] = len(values)
    if loop is not None:
        out["loop.stats.stop_reasons"] = len(loop.stats.stop_reasons)
    return out


def following_gaps(result: dict[str, Any], threshold: float = 0.5) -> list[dict[str, Any]]:
    """Sampled intervals (after the first) in which the robot followed for under `threshold` of the ticks,
    with the state changes in and around them."""
    changes = result["summary"].get("state_changes") or []
    gaps = []
    samples = result["samples"]
    for prev, s in zip(samples, samples[1:]):
        if s["follow_share"] < threshold:
            lo, hi = prev["sim_t"] - 5.0, s["sim_t"] + 5.0
            gaps.append({"from_s": prev["sim_t"], "to_s": s["sim_t"], "follow_share": s["follow_share"],
                         "changes": [c for c in changes if lo <= c["time"] <= hi][:12]})
    return gaps


def verdict(result: dict[str, Any], limit_mb: float = RSS_GROWTH_LIMIT_MB) -> list[str]:
    """Reasons this run fails the endurance goal; empty when it passes."""
    s = result["summary"]
    bad = []
    if s["exit_reason"] != "duration":
        bad.append(f"ended by {s['exit_reason']!r}, not duration")
    if result["rss_growth_mb"] is None:
        bad.append("no RSS sample after warm-up")
    elif result["rss_growth_mb"] >= limit_mb:
        bad.append(f"RSS grew {result['rss_growth_mb']:.1f} MB after warm-up (limit {limit_mb} MB)")
    if result["end_state"] not in FOLLOWING_STATES:
        bad.append(f"not following at the end (state {result['end_state']})")
    return bad


def _wait_peak(cmd: list[str], env: dict[str, str] | None = None) -> tuple[int, float, float]:
    """Run `cmd`; (exit status, peak RSS in MB of that one process, wall s). wait4 gives that child's own rusage."""
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_maxrss / 1024.0, time.monotonic() - t0  # ru_maxrss is in kB on Linux


def run_child(config: str, args: argparse.Namespace) -> dict[str, Any]:
    """This script in a child process for `config`; its JSON result plus the child's peak RSS."""
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tmp:
        out = tmp.name
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", config, "--out", out,
           "--duration", str(args.duration), "--interval", str(args.interval), "--warmup", str(args.warmup)]
    if args.bound_fake_records is not None:
        cmd += ["--bound-fake-records", str(args.bound_fake_records)]
    code, peak, wall = _wait_peak(cmd)
    try:
        result = json.loads(Path(out).read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{config}: the child run failed (exit {code}, {exc})")
    finally:
        Path(out).unlink(missing_ok=True)
    result["peak_rss_mb"] = round(peak, 1)
    result["process_wall_s"] = round(wall, 1)
    if args.robot_run_peak:
        robot = str(Path(sys.executable).with_name("robot"))
        rcode, rpeak, _ = _wait_peak([robot, "run", config, "--set", "fake=true", "--no-status",
                                      "--duration", str(args.robot_run_peak)])
        result["robot_run_peak_rss_mb"] = round(rpeak, 1)
        result["robot_run_exit"] = rcode
    return result


def format_row(r: dict[str, Any]) -> str:
    s = r["summary"]
    rr = r.get("robot_run_peak_rss_mb")
    return (f"| {Path(r['config']).name} | {s['sim_time_s']:.0f} | {s['wall_time_s']:.0f} | {s['time_factor']:.1f}x "
            f"| {s['exit_reason']} | {r['end_state']} | {s['within_tolerance_share'] * 100:.1f} % | {s['times_lost']} "
            f"| {s['longest_loss_s']:.1f} | {s['overruns']} | {r['rss_warm_mb']} | {r['rss_end_mb']} "
            f"| {r['rss_max_after_warm_mb']} | {r['rss_growth_mb']:+.2f} | {r.get('peak_rss_mb', 'n/a')} | {'n/a' if rr is None else rr} |")


HEADER = ("| config | sim s | wall s | time factor | exit | end state | within 0.15 m | times lost | longest loss s "
          "| overruns | RSS warm MB | RSS end MB | RSS max MB | growth MB | peak RSS MB | `robot run` peak MB |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def machine() -> str:
    model = "unknown CPU"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{time.strftime('%Y-%m-%d')}, {os.cpu_count()} CPUs ({model}), Python {sys.version.split()[0]}"


def main(argv: list[str] | None = None) -> int:
    from robot.progress import progress

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="*", help="platform configs (default: every configs/*.yaml)")
    ap.add_argument("--duration", type=float, default=3600.0, help="simulated seconds per config")
    ap.add_argument("--interval", type=float, default=60.0, help="simulated seconds between memory samples")
    ap.add_argument("--warmup", type=float, default=120.0, help="simulated seconds before the reference RSS")
    ap.add_argument("--robot-run-peak", type=float, default=0.0, metavar="S",
                    help="also measure the peak RSS of a real `robot run` process of S simulated seconds")
    ap.add_argument("--bound-fake-records", type=int, default=None, metavar="N",
                    help="keep only the newest N records in each byte-level fake (the sim side), to measure "
                         "the robot's own memory")
    ap.add_argument("--json", default=None, help="write every result here")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.child:
        result = run_one(args.child, args.duration, args.interval, args.warmup,
                         bound_fake_records=args.bound_fake_records)
        Path(args.out).write_text(json.dumps(result))
        return 0
    configs = args.configs or sorted(str(p.relative_to(ROOT)) for p in (ROOT / "configs").glob("*.yaml"))
    print(f"endurance, {machine()}\n")
    results, failed = [], False
    with progress(len(configs), "endurance", unit="config") as bar:
        for config in configs:
            r = run_child(config, args)
            results.append(r)
            bad = verdict(r)
            failed |= bool(bad)
            lines = [f"{config}: {'ok' if not bad else '; '.join(bad)}"]
            for gap in following_gaps(r):
                lines.append(f"  followed only {gap['follow_share'] * 100:.0f} % of {gap['from_s']:.0f}-"
                             f"{gap['to_s']:.0f} s; changes: {gap['changes']}")
            if r["grown_types"]:
                lines.append(f"  objects grown since warm-up: {r['grown_types']}; lists: {r['list_sizes']}")
            bar.write("\n".join(lines), file=sys.stdout)
            bar.update(1)
    print("\n" + HEADER)
    for r in results:
        print(format_row(r))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
