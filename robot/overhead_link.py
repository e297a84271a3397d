"""The tracker's side of the controller link, over Zenoh (seed 003, Figure 3.3: handshake, then data).

Key expressions under `link.prefix` (P), a contract with the controller:

- `P/calibrate` (query, no payload): the controller is showing the board;
  the tracker calibrates on it and replies `{"ok": true, "homography":
  [[...] x3]}` (image px -> table m) or `{"ok": false, "error": "..."}`;
- `P/identify` (query, payload a JSON list of car names): the tracker
  names the cars it sees left to right and replies `{"ok": true, "cars":
  [report, ...]}` or `{"ok": false, "error": "..."}`;
- `P/car/<name>` (published every frame): one report as JSON, keys
  name, t, x, y, heading, vx, vy, seen (null for a number when not seen).

Peer mode, multicast scouting off: the tracker listens on `link.listen`
(loopback by default) and the controller connects to it, so no router is
needed on one computer or a LAN; `link.connect` reaches a router instead.
Queries arrive on Zenoh's threads and are queued; the tracker's loop takes
them between frames, so tracking never runs on two threads at once.
"""

from __future__ import annotations

import json
import logging
import queue
from dataclasses import dataclass
from typing import Any, Sequence

from core.errors import ConfigError
from vision.overhead.report import CarReport

log = logging.getLogger(__name__)


def open_session(listen: Sequence[str] = (), connect: Sequence[str] = ()) -> Any:
    """A Zenoh peer session on explicit endpoints (no multicast scouting)."""
    try:
        import zenoh
    except ImportError:
        raise ConfigError("link.zenoh: the Zenoh link needs eclipse-zenoh (pip install '.[overhead]')") from None
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises its own ZError for a bad or busy endpoint
        raise ConfigError(f"link: cannot open a Zenoh session on listen={list(listen)} connect={list(connect)}: {exc}") from None


@dataclass
class Request:
    """A controller request waiting for the tracker's loop."""

    kind: str                 # "calibrate" or "identify"
    names: list[str]
    query: Any
    key: str

    def answer(self, body: dict) -> None:
        self.query.reply(self.key, json.dumps(body).encode())
        self.query = None     # Zenoh finalises the query when the last reference goes


def parse_names(payload: bytes | None) -> list[str]:
    """The identify payload: a JSON list of distinct, non-empty car names."""
    try:
        names = json.loads(payload.decode()) if payload else None
    except (UnicodeDecodeError, json.JSONDecodeError):
        names = None
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n and "/" not in n for n in names):
        raise ValueError("identify: expected a JSON list of car names (non-empty strings without '/')")
    if len(set(names)) != len(names):
        raise ValueError("identify: car names must be distinct")
    return names


class TrackerLink:
    """Queryables for calibrate/identify, one publisher per car."""

    def __init__(self, cfg: Any) -> None:
        self.prefix = cfg.prefix.rstrip("/")
        self.wait = cfg.wait
        self.session = open_session(cfg.listen, cfg.connect)
        self._queue: "queue.Queue[Request]" = queue.Queue()
        self._pubs: dict[str, Any] = {}
        self._queryables = [
            self.session.declare_queryable(f"{self.prefix}/calibrate", self._on_calibrate),
            self.session.declare_queryable(f"{self.prefix}/identify", self._on_identify),
        ]

    def _on_calibrate(self, query: Any) -> None:
        self._queue.put(Request("calibrate", [], query, f"{self.prefix}/calibrate"))

    def _on_identify(self, query: Any) -> None:
        key = f"{self.prefix}/identify"
        payload = query.payload.to_bytes() if query.payload is not None else None
        try:
            names = parse_names(payload)
        except ValueError as exc:
            query.reply(key, json.dumps({"ok": False, "error": str(exc)}).encode())
            return
        self._queue.put(Request("identify", names, query, key))

    def next_request(self) -> Request | None:
        """The next request, waiting up to `link.wait` seconds (None: nothing came)."""
        try:
            return self._queue.get(timeout=self.wait)
        except queue.Empty:
            return None

    def poll_request(self) -> Request | None:
        try:
            return self._queue.get_nowait()
        except queue.Empty:
            return None

    def publish(self, reports: Sequence[CarReport]) -> None:
        for r in reports:
            pub = self._pubs.get(r.name)
            if pub is None:
                pub = self._pubs[r.name] = self.session.declare_publisher(f"{self.prefix}/car/{r.name}")
            pub.put(json.dumps(r.as_dict()).encode())

    def close(self) -> None:
        for q in self._queryables:
            q.undeclare()
        for p in self._pubs.values():
            p.undeclare()
        self.session.close()
