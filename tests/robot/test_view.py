"""The operator page's server over HTTP, fed by a real simulated loop in this process."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import pytest

pytest.importorskip("aiohttp", reason="the `view` extra (aiohttp) is not installed")

from core.errors import ConfigError  # noqa: E402
from robot.assemble import build_robot  # noqa: E402
from robot.config import load_config  # noqa: E402
from robot.view.server import open_view, parse_address  # noqa: E402


def _req(url: str, body: dict | None = None) -> tuple[int, dict | bytes]:
    data = None if body is None else json.dumps(body).encode()
    try:
        with urllib.request.urlopen(urllib.request.Request(url, data=data), timeout=5) as r:
            raw, code, kind = r.read(), r.status, r.headers.get("Content-Type", "")
    except urllib.error.HTTPError as e:
        raw, code, kind = e.read(), e.code, e.headers.get("Content-Type", "")
    return code, json.loads(raw) if "json" in kind else raw


@pytest.fixture()
def running():
    robot = build_robot(load_config(None))
    loop = robot.make_loop([])
    view = open_view("127.0.0.1:0", robot, loop)
    robot.open()
    period, next_tick = loop.limits.period, 0.0

    def advance(seconds: float) -> None:
        nonlocal next_tick
        end = robot.clock.now() + seconds
        while robot.clock.now() < end:
            now = robot.runner.step()
            if now >= next_tick - 1e-9:
                loop.tick(now)
                robot.runner.settle()
                next_tick += period

    try:
        yield robot, loop, view, advance
    finally:
        view.close()
        robot.close()


def test_state_frame_and_stop_over_http(running) -> None:
    robot, loop, view, advance = running
    base = view.url
    assert "token" not in base  # loopback: no token
    advance(1.5)
    code, s = _req(base + "api/state")
    assert code == 200 and s["state"] in ("centre", "follow") and s["target"]["distance"] > 0
    assert s["last_change"]["to"] == s["state"] and s["last_change"]["reason"]
    assert len(s["history"]) == s["tick"] and s["base"]["battery_fraction"] is not None
    t_mid = s["history"][len(s["history"]) // 2][0]
    code, newer = _req(base + f"api/state?since={t_mid}")
    assert [h[0] for h in newer["history"]] == [h[0] for h in s["history"] if h[0] > t_mid]  # only what is new
    assert _req(base + "api/state?since=soon")[0] == 400
    code, jpg = _req(base + "frame.jpg")
    assert code == 200 and jpg[:2] == b"\xff\xd8"
    assert robot.world.body.v > 0.05  # following
    assert _req(base + "api/stop", {})[0] == 200
    advance(1.5)
    ticks = s["tick"]
    code, s = _req(base + "api/state")
    assert s["stopped"] and s["command"]["v"] == 0.0 and s["tick"] > ticks  # the loop (and its page) go on
    assert abs(robot.world.body.v) < 1e-3 and abs(robot.world.body.w) < 1e-3
    assert any("operator stop" in r for r in loop.stats.stop_reasons)


def test_colour_learning_refuses_a_box_outside_the_frame(running) -> None:
    robot, loop, view, advance = running
    assert _req(view.url + "api/colour", {"box": [10, 10, 20, 20]})[0] == 400  # no frame yet
    advance(0.5)
    code, r = _req(view.url + "api/colour", {"box": [310, 10, 20, 20]})
    assert code == 400 and "inside the 320x240 image" in r["error"]
    assert _req(view.url + "api/colour/save", {})[0] == 400  # nothing learned
    code, r = _req(view.url + "api/colour", {"box": [10, 200, 20, 20], "space": "hsv"})
    assert code == 200 and "space: hsv" in r["yaml"]


def test_view_addresses() -> None:
    assert parse_address("8080") == ("127.0.0.1", 8080)
    assert parse_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad in ("http", "host:99999", ""):
        with pytest.raises(ConfigError, match="--view"):
            parse_address(bad)


def test_the_pages_arrow_keys_drive_by_hand_and_lapse(running) -> None:
    robot, loop, view, advance = running
    advance(0.5)
    assert _req(view.url + "api/drive", {"key": "sideways"})[0] == 400
    for _ in range(5):  # a held key: the page repeats it every 100 ms
        assert _req(view.url + "api/drive", {"key": "left"}) == (200, {"manual": True})
        advance(0.1)
    code, s = _req(view.url + "api/state")
    assert s["manual"] and s["command"]["w"] > 0 and s["command"]["reason"] == "operator: left"
    advance(0.5)  # released: nothing more sent
    code, s = _req(view.url + "api/state")
    assert s["command"]["v"] == 0.0 and s["command"]["w"] == 0.0 and "no key held" in s["command"]["reason"]
    assert abs(robot.world.body.w) < 1e-3
    assert _req(view.url + "api/drive", {"key": "auto"}) == (200, {"manual": False})
    advance(0.2)
    code, s = _req(view.url + "api/state")
    assert not s["manual"] and not s["command"]["reason"].startswith("operator")


def test_a_page_served_beyond_loopback_wants_its_token() -> None:
    """Off loopback the page gets a token (printed in its URL); a request without it, or with another, is 403."""
    robot = build_robot(load_config(None))
    loop = robot.make_loop([])
    view = open_view("0.0.0.0:0", robot, loop)
    try:
        assert view.token and f"token={view.token}" in view.url
        port = view.url.split("://", 1)[1].split("/", 1)[0].rsplit(":", 1)[1]
        base = f"http://127.0.0.1:{port}/"
        assert _req(base + "api/state")[0] == 403
        assert _req(base + "api/state?token=not-it")[0] == 403
        code, s = _req(base + f"api/state?token={view.token}")
        assert code == 200 and "state" in s
        requests = view.requests
        assert _req(base + "api/stop", {})[0] == 403 and view.requests == requests + 1  # refused, and counted
    finally:
        view.close()
