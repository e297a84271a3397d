"""End to end: `robot run` of the default simulated robot finds and follows the ball."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from robot.cli import main

pytestmark = pytest.mark.slow  # whole-robot runs, one through the installed command

REPO = Path(__file__).resolve().parents[2]

KEYS = {"time_to_acquire_s", "distance_error_m", "within_tolerance_share", "bearing_error_deg", "times_lost",
        "longest_loss_s", "ticks", "overruns", "exit_reason"}


def test_default_run_follows_the_ball(tmp_path: Path, capsys) -> None:
    out = tmp_path / "summary.json"
    code = main(["run", "--summary-json", str(out), "--no-status"])
    assert code == 0
    s = json.loads(out.read_text())
    assert KEYS <= set(s)
    assert set(s["distance_error_m"]) == {"mean", "median", "p95", "max"}
    assert set(s["bearing_error_deg"]) == {"median", "p95"}
    assert s["exit_reason"] == "duration"
    assert s["time_to_acquire_s"] is not None and s["time_to_acquire_s"] < 5.0
    assert s["within_tolerance_share"] >= 0.75  # within 0.25 m of the set distance for most of the run
    assert s["distance_error_m"]["median"] < 0.15
    assert s["bearing_error_deg"]["median"] < 10.0
    assert s["ticks"] == 20 * 60
    printed = capsys.readouterr().out
    assert "time to first acquisition" in printed and "times lost" in printed and "overrun" in printed


def test_summary_is_deterministic_for_a_seed(tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    for p in (a, b):
        assert main(["run", "--duration", "10", "--seed", "5", "--summary-json", str(p), "--no-status"]) == 0
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    for k in ("wall_time_s", "time_factor", "mean_tick_ms", "worst_tick_ms", "overruns"):
        ja.pop(k), jb.pop(k)
    assert ja == jb


def test_installed_command_runs_and_exits_cleanly(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("robot")
    proc = subprocess.run([str(exe), "run", "--duration", "3", "--summary-json", str(tmp_path / "s.json")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "exit: duration" in proc.stdout
    assert json.loads((tmp_path / "s.json").read_text())["ticks"] == 60
