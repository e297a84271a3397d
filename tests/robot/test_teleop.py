"""`robot teleop`: arrow keys drive gently, a released key stops within the dead-man time, readings shown."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, strategies as st

from core.types import BaseState
from robot.teleop import KEYS, KeyParser, Teleop


def test_a_held_key_lapses_after_the_deadman_time() -> None:
    t = Teleop(speed=0.15, turn=0.5, deadman=0.25)
    assert t.command(0.0).v == 0.0  # nothing pressed
    t.press("up", 1.0)
    assert t.command(1.0).v == 0.15
    assert t.command(1.25).v == 0.15
    c = t.command(1.26)
    assert (c.v, c.w) == (0.0, 0.0) and c.reason == "no key held"  # released: stopped well within 0.3 s
    t.press("left", 2.0)
    assert (t.command(2.1).v, t.command(2.1).w) == (0.0, 0.5)
    t.press("stop", 2.1)
    assert t.command(2.1).w == 0.0


def test_forward_is_refused_against_a_bumper_but_backing_off_is_not() -> None:
    t = Teleop(speed=0.15, turn=0.5)
    bumped = BaseState(0.0, bumpers=(False, True, False))
    t.press("up", 0.0)
    assert t.command(0.1, bumped).v == 0.0
    t.press("down", 0.1)
    assert t.command(0.2, bumped).v == -0.15


@given(st.binary(max_size=64))
def test_key_parser_skips_garbage(data: bytes) -> None:
    names = KeyParser().feed(data)
    assert set(names) <= set(KEYS.values())


@given(st.lists(st.sampled_from(sorted(KEYS)), max_size=10), st.data())
def test_key_parser_reads_keys_split_anywhere(seqs: list[bytes], data) -> None:
    raw = b"".join(seqs)
    cut = data.draw(st.integers(0, len(raw)))
    p = KeyParser()
    assert p.feed(raw[:cut]) + p.feed(raw[cut:]) == [KEYS[s] for s in seqs]


def _read(fd: int, seconds: float) -> str:
    out, end = b"", time.monotonic() + seconds
    while time.monotonic() < end:
        r, _, _ = select.select([fd], [], [], 0.05)
        if r:
            try:
                out += os.read(fd, 65536)
            except OSError:
                break
    return out.decode(errors="replace")


@pytest.mark.slow  # the whole robot driven through the CLI in a terminal
def test_teleop_in_a_terminal_drives_stops_and_quits(tmp_path: Path) -> None:
    master, slave = pty.openpty()
    exe = Path(sys.executable).with_name("robot")
    proc = subprocess.Popen([str(exe), "teleop", "--duration", "30"], stdin=slave, stdout=slave, stderr=slave,
                            cwd=tmp_path, close_fds=True)
    os.close(slave)
    try:
        seen = _read(master, 0.5)
        deadline = time.monotonic() + 30
        while "arrow keys" not in seen and time.monotonic() < deadline:
            seen += _read(master, 0.2)
        assert "arrow keys" in seen, seen
        driving = ""
        for _ in range(30):  # hold "up" as a terminal's auto-repeat sends it
            os.write(master, b"\x1b[A")
            driving += _read(master, 0.05)
        moving = [float(m) for m in re.findall(r"\| v ([+-]\d+\.\d+) m/s", driving)]
        assert "cmd v +0.15" in driving and max(moving) > 0.1, driving[-400:]
        released = _read(master, 1.5)
        assert "(no key held)" in released
        last = [float(m) for m in re.findall(r"\| v ([+-]\d+\.\d+) m/s", released)][-1]
        assert abs(last) < 0.01  # the base itself stopped
        assert re.search(r"bump \.\.\. \| ranges [\d. -]+ \| bat 12\.\d V", released)
        os.write(master, b"q")
        assert proc.wait(timeout=20) == 0
        assert "stopped" in _read(master, 0.5)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
