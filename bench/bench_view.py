"""What the operator page and the recorder cost the loop: the same real-time simulated run, four ways.

    .venv/bin/python bench/bench_view.py [--duration 20]

1. plain `robot run --realtime`;
2. with `--view` and no page open;
3. with `--view` and the page open in headless Chromium (it polls the state
   every 150 ms and fetches each new frame);
4. with `--record` (PNG frames) and, for size, `--record-format jpeg`.

The loop's cost is the summary's mean and worst tick time (`compute_s`:
the tick's own work, measured by the loop; a server or writer thread that
holds the interpreter shows up there as a slower tick). Reported as ratios
to run 1, measured in the same invocation, so a busy machine slows all
alike. Needs Chromium (Debian's `chromium`) and Playwright for run 3.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROBOT = Path(sys.executable).with_name("robot")


def run(args: list[str], tmp: Path, duration: float, browser: bool = False) -> dict:
    out = tmp / "s.json"
    cmd = [str(ROBOT), "run", "--realtime", "--no-status", "--duration", str(duration), "--summary-json", str(out),
           *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp)
    if browser:
        line = ""
        while "operator page" not in line:
            line = proc.stderr.readline()
        url = re.search(r"(http\S+)", line).group(1)
        from playwright.sync_api import sync_playwright

        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=shutil.which("chromium"), args=["--no-sandbox"])
            page = b.new_page()
            page.goto(url)
            proc.wait()
            b.close()
    proc.communicate()
    return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        cases = [("plain", [], False), ("--view, page closed", ["--view", "0"], False),
                 ("--view, page open", ["--view", "0"], True),
                 ("--record (png)", ["--record", str(tmp / "r.mcap")], False),
                 ("--record-format jpeg", ["--record", str(tmp / "j.mcap"), "--record-format", "jpeg"], False)]
        for name, args, browser in cases:
            if browser and not shutil.which("chromium"):
                continue
            s = run(args, tmp, a.duration, browser)
            size = ""
            for flag in ("r.mcap", "j.mcap"):
                if any(flag in x for x in args):
                    size = f"{(tmp / flag).stat().st_size / 1e6 / a.duration:.2f} MB/s"
            rows.append((name, s["mean_tick_ms"], s["worst_tick_ms"], s["ticks"], size))
    base = rows[0][1]
    print(f"| run ({a.duration:.0f} s, real time) | mean tick (ms) | vs plain | worst tick (ms) | ticks | file |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, mean, worst, ticks, size in rows:
        print(f"| {name} | {mean:.2f} | {mean / base:.2f}x | {worst:.1f} | {ticks} | {size} |")


if __name__ == "__main__":
    main()
