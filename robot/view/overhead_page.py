"""`robot overhead --view [HOST:]PORT`: the live page of the overhead tracker, in the operator page's style.

robot/view/server.py's page is built around a robot's tick (a stop latch
on the behaviour, teleop keys, a base's readings), none of which a camera
over a table has, so this is a page of its own that reuses that server's
parts: the address parsing, the loopback/token rule and its JSON encoding.
The same shape too: the observer only keeps a reference to the newest
frame and reports; drawing, JPEG encoding and JSON happen in the server's
thread when a browser asks.

Routes:
  GET /            the page (static/overhead.html)
  GET /api/state   {"t", "frames", "cars": [name,t,x,y,heading,vx,vy,seen per car], "frame_size"}
  GET /frame.jpg   the newest frame with each seen car's outline, a heading line and its name
"""

from __future__ import annotations

import asyncio
import secrets
import sys
import threading
from typing import Any, Sequence

import cv2
import numpy as np

from core.errors import ConfigError
from robot.overhead_record import car_outline
from robot.view.server import LOOPBACK, STATIC, _dumps, parse_address, serve_app, token_auth
from vision.overhead.report import CarReport


def draw_cars(frame: np.ndarray, reports: Sequence[CarReport], hom: Any, car_size: tuple[float, float]) -> np.ndarray:
    """The frame with each seen car's outline, a line from its centre to its front, and its name."""
    img = frame.copy() if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    for r in reports:
        box = car_outline(hom, r, *car_size)
        if box is None:
            continue
        pts = np.round(box).astype(np.int32)
        cv2.polylines(img, [pts], True, (40, 255, 40), 1, cv2.LINE_AA)
        centre = pts.mean(axis=0).astype(int)
        front = ((pts[0] + pts[1]) / 2).astype(int)
        cv2.line(img, tuple(int(v) for v in centre), tuple(int(v) for v in front), (20, 200, 255), 2, cv2.LINE_AA)
        cv2.putText(img, r.name, (int(pts[:, 0].min()), max(10, int(pts[:, 1].min()) - 3)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, (40, 255, 40), 1, cv2.LINE_AA)
    return img


class OverheadView:
    """The observer (`(t, frame, reports, tracker)`) plus the server thread; `close()` stops the server."""

    def __init__(self, host: str, port: int, car_size: tuple[float, float], token: str | None = None,
                 out: Any = None) -> None:
        self.host, self.port = host, port
        self.car_size = car_size
        self.token = token
        self._latest: tuple[float, np.ndarray, list[CarReport], Any] | None = None
        self.frames = 0
        self._jpeg: tuple[int, bytes] | None = None
        self.requests = 0
        self._aloop: asyncio.AbstractEventLoop | None = None
        self._runner = None
        self._failed: BaseException | None = None
        ready = threading.Event()
        self._thread = threading.Thread(target=self._serve, args=(ready,), name="overhead-page", daemon=True)
        self._thread.start()
        ready.wait(10)
        if self._failed is not None:
            raise ConfigError(f"--view {host}:{port}: cannot serve the page ({self._failed})")
        q = f"?token={token}" if token else ""
        self.url = f"http://{host if ':' not in host else '[' + host + ']'}:{self.port}/{q}"
        print(f"overhead page: {self.url}", file=out or sys.stderr, flush=True)

    def __call__(self, t: float, frame: np.ndarray, reports: Sequence[CarReport], tracker: Any) -> None:
        self._latest = (t, frame, list(reports), tracker.hom)
        self.frames += 1

    def state(self) -> dict[str, Any]:
        latest = self._latest
        if latest is None:
            return {"t": None, "frames": 0, "cars": [], "frame_size": None}
        t, frame, reps, _ = latest
        return {"t": t, "frames": self.frames, "cars": [r.as_dict() for r in reps],
                "frame_size": [frame.shape[1], frame.shape[0]]}

    def frame_jpeg(self) -> bytes | None:
        latest = self._latest
        if latest is None:
            return None
        frames = self.frames
        if self._jpeg is not None and self._jpeg[0] == frames:
            return self._jpeg[1]
        _, frame, reps, hom = latest
        ok, buf = cv2.imencode(".jpg", draw_cars(frame, reps, hom, self.car_size), [cv2.IMWRITE_JPEG_QUALITY, 80])
        if not ok:
            return None
        self._jpeg = (frames, buf.tobytes())
        return self._jpeg[1]

    # ---- the server thread -------------------------------------------------------------------
    def _serve(self, ready: threading.Event) -> None:
        from aiohttp import web

        app = web.Application(middlewares=[token_auth(self)])
        app.add_routes([web.get("/", self._index), web.get("/api/state", self._api_state),
                        web.get("/frame.jpg", self._frame)])
        serve_app(self, app, ready)

    async def _index(self, request):
        from aiohttp import web

        return web.FileResponse(STATIC / "overhead.html", headers={"Cache-Control": "no-store"})

    async def _api_state(self, request):
        from aiohttp import web

        return web.json_response(self.state(), dumps=_dumps)

    async def _frame(self, request):
        from aiohttp import web

        data = self.frame_jpeg()
        if data is None:
            return web.Response(status=503, text="no frame yet")
        return web.Response(body=data, content_type="image/jpeg", headers={"Cache-Control": "no-store"})

    def close(self) -> None:
        if self._aloop is not None and self._aloop.is_running():
            self._aloop.call_soon_threadsafe(self._aloop.stop)
        self._thread.join(timeout=5)


def open_overhead_view(spec: str, car_size: tuple[float, float], out: Any = None) -> OverheadView:
    """Serve the page; a token is made (and printed in the URL) unless bound to loopback, as for `robot run --view`."""
    host, port = parse_address(spec)
    token = None if host in LOOPBACK else secrets.token_urlsafe(16)
    return OverheadView(host, port, car_size, token, out)


__all__ = ["OverheadView", "open_overhead_view", "draw_cars"]
