"""The process-wide safety net (issue 9, part 5): whatever ends a process, its open bases are stopped.

The subprocess tests are the real thing: a child Python process opens the
real Kobuki driver on a pseudo-terminal whose other end is the byte-level
fake Kobuki, served here in this process with its own watchdog switched
off (it would hold the last command forever). The child starts the base
driving and then ends badly; only the bytes the child sent before it died
can stop the fake's wheels.
"""

from __future__ import annotations

import gc
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import weakref
from pathlib import Path

import pytest

from drivers import safety_net
from fakes.kobuki.firmware import KobukiFakeOptions
from fakes.kobuki.serve import _Session
from fakes.runner import RealTimeServer
from robot.assemble import build_robot
from robot.config import load_config

REPO = Path(__file__).resolve().parents[2]

CHILD = textwrap.dedent("""
    import sys, time
    from core.clock import RealClock
    from robot.assemble import BASE_DRIVERS, import_object
    from robot.config import load_config

    port, mode = sys.argv[1], sys.argv[2]
    cfg = load_config("configs/kobuki.yaml", [f"base.port={port}"])
    base = import_object(BASE_DRIVERS["kobuki"])(cfg.base, RealClock())
    base.open()
    base.drive(0.2, 0.0)
    print("driving", flush=True)
    sys.stdin.readline()  # until the fake has seen the wheels turn
    if mode == "raise":
        raise RuntimeError("a bench script with a bug")
    if mode == "exit":
        sys.exit(0)  # the base is never closed
    while True:  # until a signal arrives
        base.drive(0.2, 0.0)
        time.sleep(0.05)
""")


def _wait(cond, timeout: float = 10.0) -> bool:
    """Poll `cond` until it holds (True) or `timeout` s pass (False). Waiting, not timing."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


class _FakeKobuki:
    """The fake Kobuki on a pty in this process; `body` is its wheels' commanded motion."""

    def __enter__(self) -> "_FakeKobuki":
        self.session = _Session(KobukiFakeOptions(watchdog=None))
        self.server = RealTimeServer(lambda: self.session, pty=True).start()
        return self

    @property
    def body(self):
        return self.session.world.body

    @property
    def stop_received(self) -> bool:
        """The last base-control command asked both wheels for 0 m/s (the firmware then slews them down)."""
        return self.session.firmware.target == (0.0, 0.0)

    def __exit__(self, *exc) -> None:
        self.server.stop()


def _child(tmp_path: Path, port: str, mode: str) -> subprocess.Popen:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    # A shell without job control starts background commands with SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler in the child: give it the default disposition a terminal's process has.
    return subprocess.Popen([sys.executable, str(script), port, mode], cwd=REPO, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


@pytest.mark.parametrize("mode", ["raise", "exit", "sigterm", "sigint"])
def test_a_process_that_ends_with_its_base_driving_stops_it(mode: str, tmp_path: Path) -> None:
    with _FakeKobuki() as fake:
        proc = _child(tmp_path, fake.server.address, mode)
        try:
            assert proc.stdout.readline().strip() == "driving", proc.stderr.read()
            assert _wait(lambda: fake.body.cmd_v > 0.15), "the fake never saw the base driving"
            proc.stdin.write("go\n")
            proc.stdin.flush()
            if mode == "sigterm":
                proc.send_signal(signal.SIGTERM)
            elif mode == "sigint":
                proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert _wait(lambda: fake.stop_received), f"no stop reached the base; child stderr:\n{err}"
        assert _wait(lambda: fake.body.cmd_v == 0.0 and fake.body.cmd_w == 0.0), \
            f"the base was left driving at {fake.body.cmd_v} m/s; child stderr:\n{err}"
    expected = {"raise": 1, "exit": 0, "sigterm": safety_net.SIGTERM_EXIT,
                "sigint": -signal.SIGINT}[mode]  # Python ends itself by SIGINT after an uncaught Ctrl-C
    assert proc.returncode == expected, err
    assert "safety net" in err  # it says what it did
    if mode == "raise":  # stopped first, then the traceback
        assert err.index("safety net") < err.index("Traceback")
        assert "a bench script with a bug" in err


def test_each_open_device_is_stopped_and_closed_once_and_dropped_when_gone(tmp_path: Path) -> None:
    from tests.robot.test_loop import _world

    robot = build_robot(load_config(REPO / "configs/sim.yaml", ["pantilt.type=sim"]), _world(tmp_path))
    robot.open()
    try:
        robot.base.drive(0.3, 0.0)
        assert robot.world.body.cmd_v == pytest.approx(0.3)
        assert robot.base in safety_net.watched() and robot.pantilt in safety_net.watched()
        assert robot.camera not in safety_net.watched()  # nothing to stop on a camera
        handled = safety_net.stop_all("test")
        assert robot.base.name in handled and robot.pantilt.name in handled
        assert robot.world.body.cmd_v == 0.0 and robot.base.closed and robot.pantilt.closed
        assert safety_net.stop_all("test again") == []  # once
    finally:
        robot.close()
    # a device that was closed, or dropped without closing, leaves the registry
    robot2 = build_robot(load_config(REPO / "configs/sim.yaml", ["pantilt.type=sim"]), _world(tmp_path))
    robot2.open()
    assert robot2.base in safety_net.watched()
    robot2.close()
    assert robot2.base not in safety_net.watched() and robot2.pantilt not in safety_net.watched()
    robot3 = build_robot(load_config(REPO / "configs/sim.yaml"), _world(tmp_path))
    robot3.base.open()
    key, ref = id(robot3.base), weakref.ref(robot3.base)
    assert key in safety_net._devices
    del robot3
    gc.collect()
    assert ref() is None and key not in safety_net._devices


@pytest.mark.slow  # robot run of the whole robot in a subprocess
@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, "signal"), (signal.SIGINT, "interrupted")])
def test_robot_run_stops_first_on_a_signal_and_reports_it(sig: int, code: str, tmp_path: Path) -> None:
    summary = tmp_path / "summary.json"
    proc = subprocess.Popen([sys.executable, "-m", "robot.cli", "run", "configs/sim.yaml", "--realtime",
                             "--duration", "60", "--no-status", "--summary-json", str(summary),
                             "--log-level", "INFO"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        while True:
            line = proc.stderr.readline()
            assert line, "robot run ended before it was running"
            if " running (" in line:
                break
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    s = json.loads(summary.read_text())
    assert s["exit_reason"] == "interrupted"
    stop = s["emergency_stops"][-1]
    assert stop["code"] == code and signal.Signals(sig).name in stop["reason"]
    assert stop["time"] <= s["sim_time_s"]  # recorded before the run's clock was read for the summary
