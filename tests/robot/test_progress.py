"""Long work shows a progress bar with a time estimate on a terminal and writes nothing of it into a pipe.

The commands run as a user runs them, in a subprocess: once with standard
error on a pipe (no bar may appear there), once on a pseudo-terminal (the
bar must appear there, with its count, its rate and its remaining time).
"""

from __future__ import annotations

import io
import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from bench.sequences import Ball, Scene
from robot.progress import is_terminal, progress

ROBOT = Path(sys.executable).parent / "robot"
REPO = Path(__file__).resolve().parents[2]
PERCEPTION = """\
tracker: kalman
target:
  colours:
    - {name: orange, space: lab, centre: [147, 169, 195], lower: [107, 11, 19], upper: [108, 11, 20]}
"""
ETA = re.compile(r"\d+/(\d+) \[\d\d:\d\d<\d\d:\d\d")  # tqdm's "done/total [elapsed<remaining"
BAR_MARKS = ("\r", "it/s", "/s]", "%|")


def _frames(tmp_path: Path, n: int = 40) -> Path:
    sc = Scene(160, 120, balls=[Ball(-0.5, 0.0, 2.0, vx=0.3)])
    d = tmp_path / "frames"
    d.mkdir()
    for i in range(n):
        cv2.imwrite(str(d / f"img{i}.png"), sc.frame(i)[0])
    (tmp_path / "p.yaml").write_text(PERCEPTION)
    return d


def _on_a_pty(argv: list[str], cwd: Path, limit: float = 300.0) -> tuple[int, str]:
    """Run with standard error on a pseudo-terminal (stdout to a pipe); what the terminal showed."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave,
                            env={**os.environ, "COLUMNS": "100"})
    os.close(slave)
    seen = b""
    deadline = time.monotonic() + limit  # a deadline so a hung run fails, not a speed claim
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # the child closed its end
                    break
                if not chunk:
                    break
                seen += chunk
            elif proc.poll() is not None:
                break
        proc.stdout.read()
        code = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    return code, seen.decode(errors="replace")


def test_robot_track_draws_a_bar_with_an_estimate_on_a_terminal(tmp_path: Path) -> None:
    folder = _frames(tmp_path)
    code, shown = _on_a_pty([str(ROBOT), "track", str(folder), "--perception", "p.yaml", "--init", "52,42,20,20",
                             "--out", "out.csv"], tmp_path)
    assert code == 0, shown
    assert "robot track" in shown and "frame" in shown
    totals = {int(m.group(1)) for m in ETA.finditer(shown)}
    assert totals == {40}, shown  # the folder's frame count is the total, so there is a remaining time
    assert "robot track: " in shown  # the closing summary line still comes
    assert (tmp_path / "out.csv").read_text().count("\n") >= 41


def test_robot_track_writes_no_bar_into_a_pipe(tmp_path: Path) -> None:
    folder = _frames(tmp_path)
    proc = subprocess.run([str(ROBOT), "track", str(folder), "--perception", "p.yaml", "--init", "52,42,20,20",
                           "--out", "out.csv"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert not any(mark in proc.stderr for mark in BAR_MARKS), proc.stderr
    lines = proc.stderr.splitlines()
    assert lines[-1].startswith("robot track: 40 frames"), proc.stderr
    assert all(" WARNING " in line for line in lines[:-1]), proc.stderr  # only log lines besides the summary


@pytest.mark.slow  # two short closed-loop worlds, twice
def test_robot_scenarios_bar_on_a_terminal_and_silence_in_a_pipe(tmp_path: Path) -> None:
    argv = [str(ROBOT), "scenarios", str(REPO / "configs/sim.yaml"), "--random", "2", "--duration", "2",
            "--jobs", "1"]
    code, shown = _on_a_pty(argv, tmp_path)
    assert code == 0, shown
    assert "robot scenarios" in shown and {int(m.group(1)) for m in ETA.finditer(shown)} == {2}, shown
    proc = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert not any(mark in proc.stderr for mark in BAR_MARKS), proc.stderr
    assert "2 random worlds" in proc.stdout


def test_the_bar_is_silent_on_a_file_and_a_closed_stream_is_no_terminal(tmp_path: Path) -> None:
    buf = io.StringIO()
    with progress(10, "work", stream=buf) as bar:
        for _ in range(10):
            bar.update(1)
    assert buf.getvalue() == ""
    closed = open(tmp_path / "x", "w")
    closed.close()
    assert not is_terminal(closed) and not is_terminal(None)


def test_the_bar_draws_on_a_pty_stream() -> None:
    master, slave = pty.openpty()
    try:
        with open(slave, "w", closefd=False) as stream:
            assert is_terminal(stream)
            with progress(5, "work", unit="step", stream=stream) as bar:
                for _ in range(5):
                    bar.update(1)
                bar.refresh()
        shown = b""
        while select.select([master], [], [], 0.2)[0]:
            shown += os.read(master, 65536)
    finally:
        os.close(slave)
        os.close(master)
    assert b"work" in shown and b"5/5" in shown
