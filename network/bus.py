"""The in-process message bus: every message crosses it as signed bytes, as it would over Zenoh.

Used by the tests and the benchmark to run a whole network deterministically
in one process. A message goes to every other endpoint (a probe only to the
camera it is addressed to) unless the receiver is down or a partition
separates the two; each receiver decodes it with its own key, so an
endpoint holding another network's key cannot be heard.
"""

from __future__ import annotations

import logging
from collections import deque
from typing import Callable

from network.messages import MessageError, Probe, decode, encode

log = logging.getLogger(__name__)


class InProcessBus:
    def __init__(self, partitioned: Callable[[str, str], bool] | None = None) -> None:
        self.endpoints: dict[str, tuple[Callable, bytes | None]] = {}
        self.down: set[str] = set()
        self.partitioned = partitioned or (lambda a, b: False)
        self.queue: deque[tuple[str, bytes, str | None]] = deque()
        self.rejected = 0
        self.delivered = 0

    def join(self, name: str, handler: Callable, key: bytes | None = None) -> None:
        """`handler(msg)` returns the messages it sends in reply."""
        self.endpoints[name] = (handler, key)

    def publish(self, sender: str, msg, key: bytes | None = None) -> None:
        own = self.endpoints.get(sender, (None, key))[1] if key is None else key
        to = msg.to if isinstance(msg, Probe) else None
        self.queue.append((sender, encode(msg, own), to))

    def inject(self, sender: str, payload: bytes) -> None:
        """Raw bytes from a peer not on the bus (tests of garbage and of foreign keys)."""
        self.queue.append((sender, payload, None))

    def flush(self, limit: int = 100000) -> int:
        """Deliver until no message is left (replies included); returns how many were delivered."""
        n = 0
        while self.queue and n < limit:
            sender, payload, to = self.queue.popleft()
            for name, (handler, key) in list(self.endpoints.items()):
                if name == sender or name in self.down or (to is not None and name != to):
                    continue
                if sender in self.down or self.partitioned(sender, name):
                    continue
                try:
                    msg = decode(payload, key)
                except MessageError as e:
                    self.rejected += 1
                    log.debug("%s dropped a message from %s: %s", name, sender, e)
                    continue
                n += 1
                for reply in handler(msg) or ():
                    self.publish(name, reply)
        self.delivered += n
        return n
