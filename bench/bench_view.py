"""What the operator page and the recorder cost the loop: the same real-time simulated run, four ways.

    .venv/bin/python bench/bench_view.py [--duration 20]

1. plain `robot run --realtime`;
2. with `--view` and no page open;
3. with `--view` and the page open in headless Chromium (it polls the state
   every 150 ms and fetches each new frame), and the same requests from a
   plain HTTP client (the server's share without the browser's rendering,
   which on a robot runs on the operator's computer, not the robot's);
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
import time
from pathlib import Path

ROBOT = Path(sys.executable).with_name("robot")


def _poll(url: str, proc: subprocess.Popen) -> None:
    """What the page asks for: the state every 150 ms and each new frame."""
    import urllib.request

    base, _, query = url.partition("?")
    sep = "&" if query else ""
    last, since = None, None
    while proc.poll() is None:
        try:
            q = query + (f"{sep}since={since}" if since is not None else "")
            with urllib.request.urlopen(f"{base}api/state?{q}", timeout=2) as r:
                s = json.loads(r.read())
            if s.get("history"):
                since = s["history"][-1][0]
            if s.get("frame_seq") != last:
                last = s.get("frame_seq")
                urllib.request.urlopen(f"{base}frame.jpg?{query}", timeout=2).read()
        except OSError:
            pass
        time.sleep(0.15)


def run(args: list[str], tmp: Path, duration: float, browser: str = "") -> dict:
    out = tmp / "s.json"
    cmd = [str(ROBOT), "run", "--realtime", "--no-status", "--duration", str(duration), "--summary-json", str(out),
           *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp)
    if browser:
        line = ""
        while "operator page" not in line:
            line = proc.stderr.readline()
        url = re.search(r"(http\S+)", line).group(1)
        if browser == "http":
            _poll(url, proc)
            proc.communicate()
            return json.loads(out.read_text())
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
    from robot.progress import progress

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each case, interleaved; the median is shown")
    a = ap.parse_args()
    results: dict[str, list] = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        cases = [("plain", [], ""), ("--view, page closed", ["--view", "0"], ""),
                 ("--view, page open (HTTP client)", ["--view", "0"], "http"),
                 ("--view, page open (headless Chromium on the same cores)", ["--view", "0"], "chromium"),
                 ("--record (png)", ["--record", str(tmp / "r.mcap")], ""),
                 ("--record-format jpeg", ["--record", str(tmp / "j.mcap"), "--record-format", "jpeg"], "")]
        todo = [c for c in cases if c[2] != "chromium" or shutil.which("chromium")]
        with progress(a.repeat * len(todo), "bench_view", unit="run") as bar:
            for _ in range(a.repeat):
                for name, args, browser in todo:
                    s = run(args, tmp, a.duration, browser)
                    size = ""
                    for flag in ("r.mcap", "j.mcap"):
                        if any(flag in x for x in args):
                            size = f"{(tmp / flag).stat().st_size / 1e6 / a.duration:.2f} MB/s"
                    results.setdefault(name, []).append((s["mean_tick_ms"], s["worst_tick_ms"], s["ticks"], size))
                    bar.update(1)
    rows = []
    for name, runs in results.items():
        runs.sort()
        mean, worst, ticks, size = runs[len(runs) // 2]
        rows.append((name, mean, worst, ticks, size))
    base = rows[0][1]
    print(f"| run ({a.duration:.0f} s, real time) | mean tick (ms) | vs plain | worst tick (ms) | ticks | file |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, mean, worst, ticks, size in rows:
        print(f"| {name} | {mean:.2f} | {mean / base:.2f}x | {worst:.1f} | {ticks} | {size} |")


if __name__ == "__main__":
    main()
