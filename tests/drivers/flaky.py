"""Test helpers that make a driver's I/O fail the way no PortError covers: a session that chokes on a crafted
input, a port whose read raises something else (a library surprise, a driver bug)."""

from __future__ import annotations

from typing import Any


def explode_on(session: Any, marker: bytes) -> None:
    """Make `session.feed` raise RuntimeError once the stream carries `marker`."""
    feed = session.feed

    def patched(data: bytes, now: float):
        if marker in data:
            raise RuntimeError("crafted input the parser could not take")
        return feed(data, now)

    session.feed = patched


class FlakyPort:
    """A real port whose read raises ValueError once `armed`; everything else passes through."""

    def __init__(self, port: Any) -> None:
        self._port = port
        self.armed = False

    def read(self, n: int = 4096) -> bytes:
        if self.armed:
            raise ValueError("unexpected value from the serial library")
        return self._port.read(n)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._port, name)
