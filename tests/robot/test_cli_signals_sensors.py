"""Ctrl-C/SIGTERM while a device is opening; declared sensors that never report (issue 14).

The signal tests run the real `robot` process against a pty that nobody
answers (a P2OS handshake would try every baud rate for several seconds),
and send the signal once the driver's first handshake bytes have arrived,
so the process is known to be inside open().
"""

from __future__ import annotations

import os
import pty
import select
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from robot.cli import main

ROOT = Path(__file__).resolve().parents[2]
PIONEER = str(ROOT / "configs" / "pioneer.yaml")
PWM = str(ROOT / "configs" / "pwm.yaml")
PROMPT = 3.0  # s: the process must be gone well before the handshake's own give-up (about 6 s)


@pytest.fixture
def silent_pty() -> Iterator[tuple[int, str]]:
    master, slave = pty.openpty()
    name = os.ttyname(slave)
    try:
        yield master, name
    finally:
        os.close(slave)
        os.close(master)


def _wait_for_bytes(fd: int, limit: float = 30.0) -> bytes:
    ready, _, _ = select.select([fd], [], [], limit)
    assert ready, "the driver never wrote its handshake"
    return os.read(fd, 256)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", ["drive", "run"])
def test_a_signal_during_the_handshake_ends_the_command_at_once(silent_pty: tuple[int, str], command: str,
                                                                  sig: signal.Signals) -> None:
    master, port = silent_pty
    argv = [sys.executable, "-m", "robot.cli", command, PIONEER, "--set", f"base.port={port}",
            "--set", "camera.fake=true", "--set", "pantilt.fake=true"]
    argv += ["--forward", "0.1"] if command == "drive" else ["--no-status"]
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for_bytes(master)  # SYNC0 went out: the process is inside open()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=PROMPT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "handshake" not in err, err  # it gave up opening, not timed out
    if command == "run":
        assert f"interrupted ({sig.name}): the base was stopped" in err
        assert err.count("the base was stopped") == 1
    else:
        assert err.strip() == "robot drive: interrupted"


@pytest.fixture(scope="module")
def silent_board() -> Iterator[str]:
    """A standalone fake MAVLink board that sends no DISTANCE_SENSOR (no --sonar)."""
    proc = subprocess.Popen([sys.executable, "-m", "robot.cli", "fake", "mavlink-pwm", "--tcp", "0"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "listening on" in line, proc.stderr.read()
        yield line.split("listening on", 1)[1].strip()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=10)


def test_check_names_each_declared_ranger_that_never_reported(silent_board: str,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["check", PWM, "--set", f"base.port={silent_board}", "--set", "camera.fake=true"])
    out = capsys.readouterr().out
    assert code == 1, out
    for i, angle in enumerate(("+0", "+30", "-30")):
        assert f"NOT REPORTING: base.ranges[{i}] (ranger id {i} at {angle} deg)" in out
    assert "3 declared sensor(s) never reported" in out


def test_check_does_not_call_declared_silent_rangers_none_fitted(silent_board: str,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """'ranges: none fitted' above 'NOT REPORTING: base.ranges[0]' contradicted itself: the rangers are fitted."""
    main(["check", PWM, "--set", f"base.port={silent_board}", "--set", "camera.fake=true"])
    lines = capsys.readouterr().out.splitlines()
    assert "ranges: none fitted" not in lines
    at = next(i for i, ln in enumerate(lines) if ln.startswith("ranges:"))
    assert lines[at] == "ranges: 3 declared, none reporting:"
    # each silent one named right under it, not after the camera line
    assert [ln.split(" (")[0] for ln in lines[at + 1:at + 4]] == [
        f"  NOT REPORTING: base.ranges[{i}]" for i in range(3)]


def test_check_passes_when_the_rangers_report(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", PWM, "--set", "fake=true"]) == 0
    assert "NOT REPORTING" not in capsys.readouterr().out


@pytest.mark.slow  # whole-robot drives through the CLI
def test_drive_refuses_without_the_declared_rangers_unless_told(silent_board: str,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    base = ["drive", PWM, "--set", f"base.port={silent_board}", "--set", "camera.fake=true", "--forward", "0.05"]
    assert main(base) == 2
    err = capsys.readouterr().err
    assert "refusing to move" in err and "base.ranges[0]" in err and "--no-sensors" in err
    assert err.count("refusing to move") == 1
    assert main([*base, "--no-sensors"]) == 0, capsys.readouterr().err


def test_a_log_line_does_not_run_into_the_live_status_line() -> None:
    import io
    import logging

    from behaviours.types import Command
    from core.types import BaseState
    from robot.loop import TickRecord
    from robot.status import StatusLine
    from vision.types import Percept

    buf = io.StringIO()
    handler = logging.StreamHandler(buf)
    root = logging.getLogger()
    root.addHandler(handler)
    line = StatusLine(buf, hz=1e9, enabled=True)
    line.attach_log()
    try:
        line(TickRecord(0.0, "search", Percept(0.0, 0, (), 1), BaseState(0.0), Command(), 0.001, False))
        logging.getLogger("robot.test").warning("a warning mid-run")
    finally:
        line.close()
        root.removeHandler(handler)
    text = buf.getvalue()
    assert "\r\x1b[Ka warning mid-run\n" in text, repr(text)


def test_a_run_error_is_said_once(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", PIONEER, "--no-status", "--set", "base.port=/dev/no-such-tty", "--set", "camera.fake=true",
                 "--set", "pantilt.fake=true"])
    err = capsys.readouterr().err
    said = [ln for ln in err.splitlines() if "/dev/no-such-tty" in ln]
    assert code == 2 and len(said) == 1 and said[0].startswith("error: "), err
