"""The randomised-scenario benchmark: `robot scenarios --random N` on every platform config, against issue 12's goals.

Why a benchmark and not a test: 200 worlds per config take far longer than
a test run may. It prints one Markdown row per config (the figures quoted in
docs/readme/bench.md) and, with --json, keeps each config's full report.

    .venv/bin/python bench/bench_scenarios.py --random 200 --seed 1
    .venv/bin/python bench/bench_scenarios.py configs/kobuki.yaml --random 20 --duration 40 --json /tmp/scen
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

REPO = Path(__file__).resolve().parent.parent
# issue 12, "done when": median within-tolerance share, its p10, longest loss, never-acquired worlds
GOALS = {"median": 0.9, "p10": 0.7, "longest_loss_s": 3.0}


def row(report: dict[str, Any], wall_s: float) -> str:
    m = report["metrics"]
    share, loss = m["within_tolerance_share"], m["longest_loss_s"]
    factors = [r["time_factor"] for r in report["runs"] if r.get("time_factor")]
    factor = sorted(factors)[len(factors) // 2] if factors else None

    def f(v: Any, nd: int = 2) -> str:
        return "n/a" if v is None else f"{v:.{nd}f}"

    return (f"| {Path(report['config']).name} | {report['worlds']} | {f(share['median'])} | {f(share['p10'])} | "
            f"{f(share['worst'])} (seed {share['worst_seed']}) | {f(loss['median'])} / {f(loss['worst'])} "
            f"(seed {loss['worst_seed']}) | {len(report['lost_over_3s'])} | {len(report['never_acquired'])} | "
            f"{f(factor, 1)}x | {wall_s / 60:.1f} |")


def verdict(report: dict[str, Any]) -> list[str]:
    """What misses the goals (empty: met)."""
    m, out = report["metrics"]["within_tolerance_share"], []
    if m["median"] is None or m["median"] < GOALS["median"]:
        out.append(f"median share {m['median']} < {GOALS['median']}")
    if m["p10"] is None or m["p10"] < GOALS["p10"]:
        out.append(f"p10 share {m['p10']} < {GOALS['p10']}")
    if report["lost_over_3s"]:
        out.append(f"lost > {GOALS['longest_loss_s']} s in worlds {report['lost_over_3s']}")
    if report["never_acquired"]:
        out.append(f"never acquired in worlds {report['never_acquired']}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    from robot.scenarios import scenarios

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="*", help="platform configs (default: every configs/*.yaml)")
    ap.add_argument("--random", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, metavar="DIR", help="write CONFIG.json reports here")
    args = ap.parse_args(argv)
    configs = args.configs or [str(p) for p in sorted((REPO / "configs").glob("*.yaml"))]
    print("| config | worlds | within tolerance, median | p10 | worst | longest loss s, median / worst | "
          "worlds lost > 3 s | never acquired | time factor, median | wall min |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    missed = 0
    for cfg in configs:  # robot scenarios draws its own bar per config
        t0 = time.monotonic()
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(args.json or tmp) / f"{Path(cfg).stem}.json"
            out.parent.mkdir(parents=True, exist_ok=True)
            scenarios(cfg, [], args.random, args.seed, args.duration, args.jobs, str(out), out=io.StringIO())
            report = json.loads(out.read_text())
        print(row(report, time.monotonic() - t0), flush=True)
        miss = verdict(report)
        if miss:
            missed += 1
            print(f"<!-- {Path(cfg).name}: {'; '.join(miss)} -->", flush=True)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
