"""The controller link over real Zenoh sessions on loopback (unique prefixes and ports, bounded waits)."""

import math
import socket
import threading
import uuid

import pytest

pytest.importorskip("zenoh")

from fakes.overhead.controller import ControllerStub  # noqa: E402
from robot.overhead import OverheadConfig, Outputs, SimSource, run  # noqa: E402
from robot.overhead_link import TrackerLink, parse_names  # noqa: E402
from core.schema import load  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def linked(tmp_path):
    world = tmp_path / "w.yaml"
    world.write_text("duration: 2.0\ncars:\n"
                     "  - {name: p, path: {type: still, x: 0.3, y: 0.4, heading: 0.5}}\n"
                     "  - {name: q, colour: [30, 30, 32], path: {type: loop, centre: [0.8, 0.45], radii: [0.15, 0.1], speed: 0.2}}\n")
    port = _free_port()
    prefix = f"test/{uuid.uuid4().hex}"
    cfg = load(OverheadConfig, {"link": {"zenoh": True, "prefix": prefix, "listen": [f"tcp/127.0.0.1:{port}"], "wait": 20.0}})
    link = TrackerLink(cfg.link)
    result: dict = {}

    def track():
        try:
            result["summary"] = run(cfg, SimSource(str(world)), Outputs(None, None), link=link)
        except Exception as exc:  # reported by the test
            result["error"] = exc

    th = threading.Thread(target=track, daemon=True)
    th.start()
    ctl = ControllerStub(prefix, [f"tcp/127.0.0.1:{port}"])
    yield ctl, th, result
    ctl.close()
    th.join(timeout=30)
    link.close()


def test_identify_before_calibration_is_refused_then_the_stream_flows(linked):
    ctl, th, result = linked
    assert ctl.identify(["left", "right"]) == {"ok": False, "error": "identify: calibrate first"}
    cal = ctl.calibrate()
    assert cal["ok"] and len(cal["homography"]) == 3
    bad = ctl.identify(["only-one"])
    assert not bad["ok"] and "named 1 cars" in bad["error"]
    ok = ctl.identify(["left", "right"])
    assert ok["ok"] and [c["name"] for c in ok["cars"]] == ["left", "right"]
    assert ok["cars"][0]["x"] == pytest.approx(0.3, abs=0.003)
    reps = ctl.wait_reports(2 * 59, timeout=20)
    th.join(timeout=30)
    assert "error" not in result
    assert {r["name"] for r in reps} == {"left", "right"}
    assert set(reps[0]) == {"name", "t", "x", "y", "heading", "vx", "vy", "seen"}
    moving = [r for r in reps if r["name"] == "right" and r["seen"] and r["t"] > 1.0]
    assert moving and all(math.hypot(r["vx"], r["vy"]) == pytest.approx(0.2, abs=0.03) for r in moving)


def test_a_bad_identify_payload_is_answered_not_queued(linked):
    ctl, th, result = linked
    assert ctl.send_raw_identify(b"not json")["error"].startswith("identify: expected a JSON list")
    assert ctl.calibrate()["ok"]
    assert ctl.identify(["a", "b"])["ok"]


@pytest.mark.parametrize("payload", [b"", b"[]", b'["a", "a"]', b'["a/b"]', b'{"names": ["a"]}', b"[1, 2]", b"\xff"])
def test_parse_names_rejects(payload):
    with pytest.raises(ValueError):
        parse_names(payload)


def test_parse_names_accepts_a_list():
    assert parse_names(b'["red", "green"]') == ["red", "green"]
