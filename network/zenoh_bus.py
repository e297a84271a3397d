"""The network's messages over Zenoh: one session per agent, peers on loopback unless a router is configured.

Key expressions: `<network>/net/<type>/<sender>` for broadcasts,
`<network>/net/probe/<to>` for a route probe (only its addressee
subscribes), `<network>/sim/...` for the simulated building. Each agent
listens on its own TCP port on `zenoh.host` and connects to the others', so
with the default host nothing leaves the machine and no multicast is used.
Payloads are the signed bytes of `network.messages`; a Zenoh config file
(TLS endpoints, access control rules) can be merged over these settings.
"""

from __future__ import annotations

import json
import logging
import queue
from pathlib import Path

from network.config import NetworkConfig
from network.messages import MessageError, Probe, decode, encode

log = logging.getLogger(__name__)


def zenoh_config(cfg: NetworkConfig, index: int | None, peers: int, base: Path,
                 cut_with: list[int] | None = None):
    """Session config for participant `index` (-1: the simulated world; None: a robot) of `peers` agents.

    A robot has no port of its own: it listens on a free port of `zenoh.host`
    and dials every agent (the agents never dial it), so any number of robots
    can join without a port plan.

    Gossip is off: every session dials every other one itself, and with
    gossip a session would learn, through any peer, where a cut-off peer
    now listens and dial it. `cut_with` (agent indices) is a simulated
    network partition made real: this agent listens on its cut-off port
    `base_port + peers + index`, which no agent outside the cut dials, and
    dials only the world and the cut-off ports of the agents on its side.
    Zenoh peers do not forward between peers (routing mode peer_to_peer), so
    the world, linked to both sides, joins nobody."""
    import zenoh

    z = cfg.zenoh
    if z.config_file:
        # A deployment's own file (TLS endpoints, access control) decides listen/connect itself.
        p = Path(z.config_file) if Path(z.config_file).is_absolute() else base / z.config_file
        conf = zenoh.Config.from_file(str(p))
        if z.router:
            conf.insert_json5("connect/endpoints", json.dumps([z.router]))
        return conf
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(z.mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    ports = [z.base_port + i for i in range(-1, peers)]
    mine = z.base_port + index if index is not None else 0
    if cut_with is not None and index is not None and index >= 0:
        mine = z.base_port + peers + index
        ports = [z.base_port - 1] + [z.base_port + peers + j for j in cut_with]
    if z.mode == "peer":
        conf.insert_json5("listen/endpoints", json.dumps([f"tcp/{z.host}:{mine}"]))
    connect = [f"tcp/{z.host}:{p}" for p in ports if p != mine] if z.mode == "peer" else []
    if z.router:
        connect.append(z.router)
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    return conf


class ZenohBus:
    """Publish messages, and queue the ones heard (decoded and checked) for the agent's own thread."""

    def __init__(self, cfg: NetworkConfig, name: str, index: int | None, peers: int, key: bytes | None,
                 base: Path, probes_for: str | None = None) -> None:
        import zenoh

        self.prefix = cfg.name
        self.name, self.key = name, key
        self._where = (cfg, index, peers, base)
        self.session = zenoh.open(zenoh_config(cfg, index, peers, base))
        self.inbox: queue.Queue = queue.Queue()
        self.rejected = 0
        self._wanted = [(f"{self.prefix}/net/*/*", self._heard)]
        self._subs = [self.session.declare_subscriber(k, h) for k, h in self._wanted]

    def reopen(self, cut_with: list[int] | None, wait: float = 10.0) -> int:
        """Close the session and open it again, cut off with `cut_with` (or back in the whole mesh: None).

        Returns how many peers the new session reached within `wait` s of
        wall time (at least the world, in simulation); the subscriptions are
        declared again, the inbox is kept. Not a lockstep path: the world
        waits for this agent's acknowledgement, which is sent after."""
        import time

        import zenoh

        self._close_session()
        cfg, index, peers, base = self._where
        self.session = zenoh.open(zenoh_config(cfg, index, peers, base, cut_with))
        self._subs = [self.session.declare_subscriber(k, h) for k, h in self._wanted]
        end = time.monotonic() + wait
        while not list(self.session.info.peers_zid()) and time.monotonic() < end:
            time.sleep(0.05)
        return len(list(self.session.info.peers_zid()))

    def _heard(self, sample) -> None:
        key = str(sample.key_expr)
        parts = key.split("/")
        if len(parts) >= 4 and parts[-2] == "probe" and parts[-1] != self.name:
            return
        try:
            msg = decode(sample.payload.to_bytes(), self.key)
        except MessageError as e:
            self.rejected += 1
            log.debug("%s dropped %s: %s", self.name, key, e)
            return
        if msg.sender == self.name:
            return
        self.inbox.put(msg)

    def publish(self, msg) -> None:
        kind = type(msg).__name__.lower()
        tail = msg.to if isinstance(msg, Probe) else msg.sender
        self.session.put(f"{self.prefix}/net/{kind}/{tail}", encode(msg, self.key))

    def put_raw(self, key: str, payload: bytes) -> None:
        self.session.put(f"{self.prefix}/{key}", payload)

    def subscribe_raw(self, key: str, handler) -> None:
        wanted = (f"{self.prefix}/{key}", lambda s: handler(str(s.key_expr), s.payload.to_bytes()))
        self._wanted.append(wanted)
        self._subs.append(self.session.declare_subscriber(*wanted))

    def close(self) -> None:
        self._close_session()

    def _close_session(self) -> None:
        for s in self._subs:
            try:
                s.undeclare()
            except Exception:  # pragma: no cover - closing anyway
                pass
        self.session.close()
