"""The operator page's server: aiohttp in its own thread, fed by a tick observer that only stores references.

Why this shape: the tick must never wait for a browser. The observer keeps
the newest tick and a minute of (time, distance, bearing, speed) samples;
everything slow (JPEG encoding, drawing the boxes, JSON) happens in the
server's thread when a page asks, and only for frames someone looks at.

Routes (all but `/` answer JSON or images):
  GET  /                 the page
  GET  /api/state        state, last change and reason, command, base readings, target, plot history
  GET  /frame.jpg        the newest frame with the boxes, id, bearing and distance drawn
  POST /api/stop         stop the base now and keep it stopped (a latch around the behaviour)
  POST /api/drive        {"key": "up"|"down"|"left"|"right"|"stop"|"auto"}: drive by hand (dead-man 0.25 s), or hand back
  POST /api/colour       {"box": [x, y, w, h], "space": "lab"}: learn the target colour from the newest frame
  POST /api/colour/save  write the config with the learned colour (to ./<config>.learned.yaml)
Bound to 127.0.0.1 unless a host is given; then every request needs the
token printed at start (`?token=` or the X-Robot-Token header).
"""

from __future__ import annotations

import asyncio
import collections
import hmac
import logging
import math
import secrets
import sys
import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from core.errors import ConfigError
from robot.loop import TickRecord
from robot.tickdata import base_to_dict, command_to_dict
from robot.view.latch import StopLatch

log = logging.getLogger(__name__)

STATIC = Path(__file__).with_name("static")
HISTORY_S = 60.0
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def parse_address(spec: str) -> tuple[str, int]:
    """'8080' -> ('127.0.0.1', 8080); 'HOST:PORT' as given; a clear error otherwise."""
    host, _, port = str(spec).rpartition(":")
    host = host.strip("[]") or "127.0.0.1"
    try:
        p = int(port)
    except ValueError:
        raise ConfigError(f"--view {spec}: expected [HOST:]PORT, e.g. 8080 or 0.0.0.0:8080") from None
    if not 0 <= p <= 65535:
        raise ConfigError(f"--view {spec}: port {p} is outside 0-65535")
    return host, p


class View:
    """The tick observer plus the server thread; `close()` stops the server."""

    def __init__(self, host: str, port: int, robot: Any, loop: Any, token: str | None = None,
                 out: Any = None) -> None:
        self.host, self.port = host, port
        self.robot, self.loop = robot, loop
        self.token = token
        self.lockstep = robot.runner is not None and not robot.runner.realtime
        from robot.teleop import Teleop

        b = robot.config.base
        self.teleop = Teleop(min(0.15, getattr(b, "max_v", 0.3)), min(math.radians(30.0), getattr(b, "max_w", 1.0)))
        self.manual = False
        self.latch = StopLatch(loop.behaviour, None if not self.lockstep else self._note_stop, self._hand)
        loop.behaviour = self.latch
        self._latest: TickRecord | None = None
        self._ticks = 0
        self._history: collections.deque = collections.deque()
        self._jpeg: tuple[int, bytes] | None = None
        self._learned: Any = None
        self.errors = 0
        self.observer_s = 0.0  # time spent in __call__, for the loop-cost measurement
        self.requests = 0
        self._aloop: asyncio.AbstractEventLoop | None = None
        self._runner = None
        ready = threading.Event()
        self._failed: BaseException | None = None
        self._thread = threading.Thread(target=self._serve, args=(ready,), name="operator-page", daemon=True)
        self._thread.start()
        ready.wait(10)
        if self._failed is not None:
            raise ConfigError(f"--view {host}:{port}: cannot serve the page ({self._failed})")
        q = f"?token={token}" if token else ""
        self.url = f"http://{host if ':' not in host else '[' + host + ']'}:{self.port}/{q}"
        print(f"operator page: {self.url}", file=out or sys.stderr, flush=True)

    # ---- the tick's side -----------------------------------------------------------------
    def __call__(self, rec: TickRecord) -> None:
        t0 = time.perf_counter()
        try:
            self._latest = rec
            self._ticks += 1
            tgt = rec.percept.followed if rec.percept is not None else None
            self._history.append((rec.now, tgt.distance if tgt is not None else None,
                                  tgt.bearing if tgt is not None else None, rec.command.v, rec.base.v))
            while self._history and self._history[0][0] < rec.now - HISTORY_S:
                self._history.popleft()
        except Exception:  # the page must never stop the robot
            self.errors += 1
        self.observer_s += time.perf_counter() - t0

    # ---- the operator's stop ---------------------------------------------------------------
    def _note_stop(self, now: float) -> None:
        """Lockstep: stop (and list it with the run's stops) from the tick's own thread, where the devices live."""
        self.loop.emergency_stop("operator stop", now=now)

    def _hand(self, now: float, state: Any):
        """In the tick: the page's keys, when it drives by hand (a key lapses after the dead-man time)."""
        if not self.manual:
            return None
        from behaviours.types import Command

        c = self.teleop.command(now, state)
        return Command(c.v, c.w, reason=f"operator: {c.reason}")

    def drive_key(self, key: str) -> None:
        """A key from the page: an arrow takes over by hand, `stop` halts the hand drive, `auto` hands back."""
        if key == "auto":
            self.manual = False
            self.teleop.press("stop", self.robot.clock.now())
        elif key in ("up", "down", "left", "right", "stop"):
            self.manual = True
            self.teleop.press(key, self.robot.clock.now())
        else:
            raise ValueError(f"key {key!r}: expected up, down, left, right, stop or auto")

    def stop_base(self) -> None:
        self.latch.trip("operator stop (page)")
        log.warning("operator page: stop pressed; the base stays stopped until the run ends")
        if not self.lockstep:  # on a real-time run stop at once from here, as the stall watchdog does
            self.loop.emergency_stop("operator stop")

    # ---- what the page reads ---------------------------------------------------------------
    def state(self, since: float | None = None) -> dict[str, Any]:
        """What the page shows; `since`: only the plot samples after that time (the page keeps its own minute)."""
        rec = self._latest
        if rec is None:
            return {"tick": 0, "state": None, "stopped": self.latch.tripped}
        changes = getattr(self.robot.behaviour, "changes", None) or []
        last = changes[-1] if changes else None
        tgt = rec.percept.followed if rec.percept is not None else None
        hist = list(self._history)
        if since is not None:
            newer = 0
            for h in reversed(hist):
                if h[0] <= since:
                    break
                newer += 1
            hist = hist[len(hist) - newer:] if newer else []
        return {
            "tick": self._ticks, "now": rec.now, "state": rec.state_name,
            "last_change": None if last is None else {"time": last.time, "from": last.source, "to": last.dest,
                                                      "reason": last.reason},
            "command": command_to_dict(rec.command), "base": base_to_dict(rec.base),
            "target": None if tgt is None else {"id": tgt.id, "bearing_deg": math.degrees(tgt.bearing),
                                                "distance": tgt.distance, "box": [tgt.box.x, tgt.box.y, tgt.box.w, tgt.box.h]},
            "targets": 0 if rec.percept is None else len(rec.percept.targets),
            "frame_seq": rec.frame.seq if rec.frame is not None else None,
            "frame_size": [rec.frame.width, rec.frame.height] if rec.frame is not None else None,
            "stopped": self.latch.tripped, "manual": self.manual, "compute_ms": 1000 * rec.compute_s,
            "history": [[t, d, None if b is None else math.degrees(b), v, bv] for t, d, b, v, bv in hist],
            "learned": self._learned_yaml(),
        }

    def _learned_yaml(self) -> str | None:
        if self._learned is None:
            return None
        from vision.colour_learn import colour_class_yaml

        return colour_class_yaml(self._learned)

    def frame_jpeg(self) -> bytes | None:
        rec = self._latest
        if rec is None or rec.frame is None:
            return None
        seq = rec.frame.seq
        if self._jpeg is not None and self._jpeg[0] == seq:
            return self._jpeg[1]
        img = draw(rec.frame.image, rec.percept, self._learned)
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 80])
        if not ok:
            return None
        self._jpeg = (seq, buf.tobytes())
        return self._jpeg[1]

    def learn(self, box: list[int], space: str, name: str) -> str:
        from vision.acquire import learn_target_colour
        from vision.types import Rect

        rec = self._latest
        if rec is None or rec.frame is None:
            raise ValueError("no frame yet")
        x, y, w, h = (int(v) for v in box)
        H, W = rec.frame.image.shape[:2]
        if w < 2 or h < 2 or x < 0 or y < 0 or x + w > W or y + h > H:
            raise ValueError(f"box {x},{y},{w},{h} must be at least 2x2 and inside the {W}x{H} image")
        if space not in ("rgb", "lab", "yuv", "hsv"):
            raise ValueError(f"space {space!r}: expected rgb, lab, yuv or hsv")
        self._learned = learn_target_colour(rec.frame.image, Rect(x, y, w, h), space=space, name=name or "target")
        self._jpeg = None
        return self._learned_yaml() or ""

    def save_learned(self) -> str:
        """Write the run's config file with the learned colour as the target's only colour; returns the path."""
        import yaml

        if self._learned is None:
            raise ValueError("nothing learned yet: drag a box on the image first")
        src = Path(self.robot.config.source)
        data = yaml.safe_load(src.read_text()) if src.is_file() else {}
        block = yaml.safe_load(self._learned_yaml())
        target = data.setdefault("perception", {}).setdefault("target", {})
        target["colours"] = block if isinstance(block, list) else [block]
        world = (data.get("sim") or {}).get("world")
        if world and not Path(world).is_absolute():  # the copy lives elsewhere: keep its world file found
            data["sim"]["world"] = str((src.parent / world).resolve())
        out = Path.cwd() / f"{src.stem or 'robot'}.learned.yaml"
        if out.resolve() == src.resolve():
            raise ValueError(f"{out} is the running config; refusing to overwrite it")
        out.write_text(f"# {src.name} with the target colour learned on the operator page\n"
                       + yaml.safe_dump(data, sort_keys=False))
        return str(out)

    # ---- the server thread -------------------------------------------------------------------
    def _serve(self, ready: threading.Event) -> None:
        from aiohttp import web

        app = web.Application(middlewares=[token_auth(self)])
        app.add_routes([web.get("/", self._index), web.get("/api/state", self._api_state),
                        web.get("/frame.jpg", self._frame), web.post("/api/stop", self._stop), web.post("/api/drive", self._drive),
                        web.post("/api/colour", self._colour), web.post("/api/colour/save", self._save)])
        serve_app(self, app, ready)

    async def _index(self, request):
        from aiohttp import web

        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def _api_state(self, request):
        from aiohttp import web

        try:
            since = float(request.query["since"]) if "since" in request.query else None
        except ValueError:
            return web.json_response({"error": "since: expected a time in seconds"}, status=400)
        return web.json_response(self.state(since), dumps=_dumps)

    async def _frame(self, request):
        from aiohttp import web

        data = self.frame_jpeg()
        if data is None:
            return web.Response(status=503, text="no frame yet")
        return web.Response(body=data, content_type="image/jpeg", headers={"Cache-Control": "no-store"})

    async def _stop(self, request):
        from aiohttp import web

        self.stop_base()
        return web.json_response({"stopped": True})

    async def _drive(self, request):
        from aiohttp import web

        try:
            self.drive_key(str((await request.json()).get("key")))
        except (ValueError, TypeError, AttributeError) as exc:
            return web.json_response({"error": str(exc)}, status=400)
        return web.json_response({"manual": self.manual})

    async def _colour(self, request):
        from aiohttp import web

        try:
            body = await request.json()
            text = self.learn(body.get("box") or [], str(body.get("space", "lab")), str(body.get("name", "target")))
        except (ValueError, TypeError) as exc:
            return web.json_response({"error": str(exc)}, status=400)
        return web.json_response({"yaml": text})

    async def _save(self, request):
        from aiohttp import web

        try:
            path = self.save_learned()
        except (ValueError, OSError) as exc:
            return web.json_response({"error": str(exc)}, status=400)
        return web.json_response({"saved": path})

    def close(self) -> None:
        if self._aloop is not None and self._aloop.is_running():
            self._aloop.call_soon_threadsafe(self._aloop.stop)
        self._thread.join(timeout=5)


def _dumps(obj: Any) -> str:
    import json

    return json.dumps(obj, allow_nan=False, default=str) if _finite(obj) else json.dumps(_clean(obj), default=str)


def _finite(obj: Any) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(_finite(v) for v in obj)
    return True


def _clean(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def draw(image: np.ndarray, percept: Any, learned: Any = None) -> np.ndarray:
    """The frame with each target's box, id, bearing and distance; pixels of a learned colour tinted."""
    img = image.copy()
    if learned is not None:
        from vision.colour import ColourSegmenter

        _, masks = ColourSegmenter([learned]).masks(image)
        m = next(iter(masks.values())) > 0
        img[m] = (0.5 * img[m] + 0.5 * np.array([255, 0, 255])).astype(np.uint8)
    if percept is not None:
        for t in percept.targets:
            on = t.id == percept.followed_id
            colour = (40, 255, 40) if on else (20, 200, 255)
            b = t.box
            cv2.rectangle(img, (b.x, b.y), (b.x + b.w - 1, b.y + b.h - 1), colour, 2 if on else 1)
            dist = f" {t.distance:.2f}m" if t.distance is not None and math.isfinite(t.distance) else ""
            cv2.putText(img, f"#{t.id} {math.degrees(t.bearing):+.0f}d{dist}", (b.x, max(10, b.y - 3)),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1, cv2.LINE_AA)
    return img


def open_view(spec: str, robot: Any, loop: Any) -> View:
    """Serve the page for this run; a token is made (and printed in the URL) unless bound to loopback."""
    host, port = parse_address(spec)
    token = None if host in LOOPBACK else secrets.token_urlsafe(16)
    view = View(host, port, robot, loop, token)
    loop.observers.append(view)
    return view


__all__ = ["View", "open_view", "parse_address", "draw"]


def token_auth(owner: Any) -> Any:
    """The pages' aiohttp middleware: counts `owner.requests`, and with `owner.token` set, refuses (403) a
    request without it (query `token` or header `X-Robot-Token`), compared in constant time."""
    from aiohttp import web

    @web.middleware
    async def auth(request, handler):
        owner.requests += 1
        if owner.token is not None:
            given = request.query.get("token") or request.headers.get("X-Robot-Token", "")
            if not hmac.compare_digest(given.encode(), owner.token.encode()):
                return web.json_response({"error": "token required: open the URL printed at start"}, status=403)
        return await handler(request)

    return auth


def serve_app(owner: Any, app: Any, ready: threading.Event) -> None:
    """Run an aiohttp `app` on `owner.host`/`owner.port` in this thread until its loop is stopped.

    Why one function: both live pages (the robot's and the overhead tracker's)
    serve from a thread of their own with the same start/fail/cleanup rules;
    `owner` gets `_aloop`, `_runner`, the bound `port`, or `_failed`, and
    `ready` is set either way so the starter never waits forever.
    """
    from aiohttp import web

    aloop = asyncio.new_event_loop()
    owner._aloop = aloop
    asyncio.set_event_loop(aloop)
    try:
        owner._runner = web.AppRunner(app, access_log=None)
        aloop.run_until_complete(owner._runner.setup())
        site = web.TCPSite(owner._runner, owner.host, owner.port)
        aloop.run_until_complete(site.start())
        owner.port = owner._runner.addresses[0][1]
    except BaseException as exc:
        owner._failed = exc
        ready.set()
        return
    ready.set()
    try:
        aloop.run_forever()
    finally:
        aloop.run_until_complete(owner._runner.cleanup())
        aloop.close()
