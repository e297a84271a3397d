"""`robot run` as a user meets it: Ctrl-C stops the base and still prints the summary; logging options; status line."""

from __future__ import annotations

import io
import selectors
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from behaviours.types import Command
from core.types import BaseState
from robot.cli import main
from robot.loop import TickRecord
from robot.status import StatusLine
from vision.types import Percept, Rect, TargetEstimate

REPO = Path(__file__).resolve().parents[2]


def _wait_for(proc: subprocess.Popen, text: str, timeout: float) -> str:
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    seen = ""
    deadline = time.monotonic() + timeout
    while text not in seen and time.monotonic() < deadline:
        if sel.select(timeout=0.5):
            line = proc.stderr.readline()
            if not line:
                break
            seen += line
    return seen


@pytest.mark.slow  # robot run of the whole robot in a subprocess
def test_ctrl_c_stops_the_base_then_prints_the_summary(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("robot")
    proc = subprocess.Popen([str(exe), "run", "--realtime", "--duration", "120", "--log-level", "INFO"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        seen = _wait_for(proc, "running", 60)
        assert "running" in seen, seen
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "base (sim): stopped" in err
    assert "exit: interrupted" in out and "ticks:" in out


def test_log_file_and_level(tmp_path: Path) -> None:
    log = tmp_path / "robot.log"
    assert main(["run", "--duration", "1", "--no-status", "--log-level", "INFO", "--log-file", str(log)]) == 0
    text = log.read_text()
    assert "sim running (simulated)" in text and "stopped" in text
    assert main(["run", "--duration", "1", "--log-level", "LOUD"]) == 2


def test_status_line_shows_state_rate_target_battery_and_factor() -> None:
    buf = io.StringIO()
    line = StatusLine(buf, sim_factor=lambda: 4.2, hz=1e9, enabled=True)
    target = TargetEstimate(1, Rect(10, 10, 5, 5), (12.0, 12.0), 25.0, 0.1, 0.0, 1.5)
    for i in range(5):
        rec = TickRecord(i * 0.05, "follow", Percept(i * 0.05, i, (target,), 1), BaseState(i * 0.05, battery_voltage=12.3),
                         Command(), 0.001, False)
        line(rec)
    text = buf.getvalue()
    last = text.split("\r")[-1]
    assert "follow" in last and "20.0 Hz" in last and "+5.7 deg" in last and "1.50 m" in last
    assert "12.3 V" in last and "sim x4.2" in last
    line.close()
    assert buf.getvalue().endswith("\n")


@pytest.mark.slow  # a whole-robot run: the Kobuki driver against its fake until the world pulls the cable
def test_a_failed_device_is_reported_once_on_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    """The pulled cable was printed three times (the runner's ERROR log, `error:`, the summary's `exit:`).

    Standard error says it once; the summary on standard output keeps its `exit:` line (a contract).
    """
    code = main(["run", str(REPO / "configs" / "kobuki.yaml"), "--set", "fake=true", "--world",
                 "base_cable_pulled.yaml", "--duration", "12", "--no-status"])
    cap = capsys.readouterr()
    assert code == 2, cap.out + cap.err
    assert cap.err.count("port went away") == 1, cap.err
    assert cap.err.startswith("error: base (kobuki, fake): poll on "), cap.err
    assert cap.out.count("port went away") == 1 and "exit: error: base (kobuki, fake)" in cap.out, cap.out
