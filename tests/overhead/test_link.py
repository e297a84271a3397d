"""The controller link over real Zenoh sessions on loopback: `robot overhead --zenoh` and the controller
stub, each in its own process (Zenoh's runtime threads must not stay in the test process, which later
forks), a unique key prefix and a free port per test, every wait bounded."""

import importlib.util
import json
import math
import socket
import subprocess
import sys
import uuid
from pathlib import Path

import pytest

from robot.overhead_link import parse_names

ROOT = Path(__file__).resolve().parents[2]
needs_zenoh = pytest.mark.skipif(importlib.util.find_spec("zenoh") is None, reason="eclipse-zenoh not installed")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@needs_zenoh
def test_controller_calibrates_identifies_and_receives_the_stream(tmp_path):
    world = tmp_path / "w.yaml"
    world.write_text("duration: 2.0\ncars:\n"
                     "  - {name: p, path: {type: still, x: 0.3, y: 0.4, heading: 0.5}}\n"
                     "  - {name: q, colour: [30, 30, 32], path: {type: loop, centre: [0.8, 0.45], radii: [0.15, 0.1], speed: 0.2}}\n")
    port, prefix = _free_port(), f"test/{uuid.uuid4().hex}"
    endpoint = f"tcp/127.0.0.1:{port}"
    out_csv = tmp_path / "o.csv"
    tracker = subprocess.Popen(
        [sys.executable, "-m", "robot.cli", "overhead", "configs/overhead/table.yaml", "--sim", str(world), "--zenoh",
         "--set", f"link.prefix={prefix}", "--set", f'link.listen=["{endpoint}"]', "--set", "link.wait=40",
         "--csv", str(out_csv)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ctl = subprocess.run([sys.executable, "-m", "fakes.overhead.controller", "--prefix", prefix, "--connect", endpoint,
                              "--names", "left,right", "--reports", str(2 * 59), "--timeout", "40"],
                             cwd=ROOT, capture_output=True, text=True, timeout=120)
        t_out, t_err = tracker.communicate(timeout=120)
    finally:
        if tracker.poll() is None:
            tracker.kill()
            tracker.communicate()
    assert ctl.returncode == 0, ctl.stderr
    assert tracker.returncode == 0, t_err
    got = json.loads(ctl.stdout)
    assert got["identify_first"] == {"ok": False, "error": "identify: calibrate first"}
    assert got["bad_payload"]["error"].startswith("identify: expected a JSON list")
    assert got["calibrate"]["ok"] and len(got["calibrate"]["homography"]) == 3
    assert not got["wrong_count"]["ok"] and "named 1 cars" in got["wrong_count"]["error"]
    ok = got["identify"]
    assert ok["ok"] and [c["name"] for c in ok["cars"]] == ["left", "right"]
    assert ok["cars"][0]["x"] == pytest.approx(0.3, abs=0.003)
    reps = got["reports"]
    assert {r["name"] for r in reps} == {"left", "right"}
    assert set(reps[0]) == {"name", "t", "x", "y", "heading", "vx", "vy", "seen"}
    moving = [r for r in reps if r["name"] == "right" and r["seen"] and r["t"] > 1.0]
    assert moving and all(math.hypot(r["vx"], r["vy"]) == pytest.approx(0.2, abs=0.03) for r in moving)
    assert out_csv.read_text().count("\n") == 1 + 2 * 60  # the same stream in the offline file


@pytest.mark.parametrize("payload", [b"", b"[]", b'["a", "a"]', b'["a/b"]', b'{"names": ["a"]}', b"[1, 2]", b"\xff"])
def test_parse_names_rejects(payload):
    with pytest.raises(ValueError):
        parse_names(payload)


def test_parse_names_accepts_a_list():
    assert parse_names(b'["red", "green"]') == ["red", "green"]
