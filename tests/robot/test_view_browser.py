"""The operator page in a real browser (headless Chromium through Playwright) during a simulated run.

Skipped, with the reason, only where Chromium or Playwright is absent;
.ci/run installs Debian's chromium where it runs as root.
"""

from __future__ import annotations

import json
import re
import selectors
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a browser against a whole robot run

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    pytest.skip("headless Chromium is not installed (Debian: apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright's Python API is not installed")
pytest.importorskip("aiohttp", reason="the `view` extra (aiohttp) is not installed")


def _start(tmp_path: Path, host: str) -> tuple[subprocess.Popen, str]:
    exe = Path(sys.executable).with_name("robot")
    proc = subprocess.Popen([str(exe), "run", "--realtime", "--duration", "40", "--no-status", "--view", f"{host}:0",
                             "--summary-json", str(tmp_path / "s.json")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    deadline, seen = time.monotonic() + 60, ""
    while "operator page:" not in seen and time.monotonic() < deadline and proc.poll() is None:
        if sel.select(timeout=0.5):
            seen += proc.stderr.readline()
    m = re.search(r"operator page: (\S+)", seen)
    if m is None:
        proc.kill()
        pytest.fail(f"no page URL printed: {seen}")
    return proc, m.group(1)


def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def test_page_shows_the_run_and_its_stop_button_stops_the_base(tmp_path: Path) -> None:
    proc, url = _start(tmp_path, "0.0.0.0")
    try:
        assert "token=" in url, "a page on a non-loopback address must need a token"
        bare = url.split("?")[0]
        assert _get(bare + "api/state")[0] == 403  # no token: refused
        assert _get(bare + "frame.jpg?token=wrong")[0] == 403
        assert _get(bare.replace("0.0.0.0", "127.0.0.1") + "api/stop")[0] in (403, 405)
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
            page = browser.new_page(viewport={"width": 1300, "height": 720})
            page.goto(url.replace("0.0.0.0", "127.0.0.1"))
            page.wait_for_function("document.getElementById('frame').naturalWidth > 0", timeout=20000)
            src0 = page.eval_on_selector("#frame", "e => e.src")
            time0 = page.inner_text("#time")
            page.wait_for_function(f"document.getElementById('frame').src !== {json.dumps(src0)}", timeout=10000)
            page.wait_for_function(f"document.getElementById('time').textContent !== {json.dumps(time0)}",
                                   timeout=10000)
            page.wait_for_function("/follow|centre|search|reacquire/.test(document.getElementById('state').textContent)",
                                   timeout=10000)
            page.wait_for_function("document.getElementById('target').textContent.startsWith('#')", timeout=15000)
            page.screenshot(path=str(tmp_path / "page.png"))
            # drag a box inside the followed target: the page learns its colour and saves it into a config
            x, y, w, h = page.evaluate("fetch(location.href.replace(/\\/(\\?|$)/, '/api/state$1')).then(r => r.json())"
                                       ".then(s => s.target.box)")
            r = page.eval_on_selector("#drag", "e => { const b = e.getBoundingClientRect(); return [b.left, b.top, b.width]; }")
            k = r[2] / 320
            cx, cy = r[0] + (x + w / 2) * k, r[1] + (y + h / 2) * k
            page.mouse.move(cx - w * k / 4, cy - h * k / 4)
            page.mouse.down()
            page.mouse.move(cx + w * k / 4, cy + h * k / 4, steps=3)
            page.mouse.up()
            page.wait_for_function("document.getElementById('learned').textContent.includes('space: lab')", timeout=5000)
            page.click("#save")
            page.wait_for_function("document.getElementById('saved').textContent.startsWith('saved: ')", timeout=5000)
            # the arrow keys drive by hand while held
            page.keyboard.down("ArrowLeft")
            page.wait_for_function("document.getElementById('mode').textContent.includes('by hand')", timeout=5000)
            page.wait_for_function("document.getElementById('command').textContent.includes('operator: left')",
                                   timeout=5000)
            page.keyboard.up("ArrowLeft")
            page.wait_for_function("document.getElementById('command').textContent.includes('no key held')",
                                   timeout=5000)
            page.click("#stop")
            page.wait_for_function("document.getElementById('state').textContent.includes('STOPPED')", timeout=5000)
            token = url.split("token=")[1]
            deadline = time.monotonic() + 10
            v = None
            while time.monotonic() < deadline:
                s = json.loads(_get(bare.replace("0.0.0.0", "127.0.0.1") + "api/state?token=" + token)[1])
                v = s["base"]["v"]
                if s["stopped"] and s["command"]["v"] == 0.0 and abs(v) < 1e-3:
                    break
                time.sleep(0.1)  # waiting on the subprocess's wall clock, not timing the robot
            browser.close()
        assert abs(v) < 1e-3, f"the base still moves at {v} m/s after stop"
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    from robot.config import load_config

    learned = load_config(tmp_path / "sim.learned.yaml")
    (colour,) = learned.perception.target.colours
    assert colour.space == "lab" and colour.centre[1] > 160  # the red ball: high a*, not the grey floor
    summary = json.loads((tmp_path / "s.json").read_text())
    assert any("operator stop" in e["reason"] for e in summary["emergency_stops"])
    assert (tmp_path / "page.png").stat().st_size > 10_000
