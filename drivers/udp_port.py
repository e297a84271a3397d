"""A UDP "port" with the read/write surface of `drivers.transport.Port` (style.md lesson 2).

Datagram out: every `write()` is one datagram. Datagrams in: `read()`
returns one datagram (waiting at most the timeout), `read_available()` all
that are queued, concatenated; protocols on UDP that need the boundaries
carry their own length (VISCA over IP does, in its 8-byte header).

The socket is connected to the peer, so the kernel drops datagrams from
anyone else, and it binds an ephemeral local port unless told otherwise.
"""

from __future__ import annotations

import errno
import logging
import select
import socket
from typing import Any
from urllib.parse import urlsplit

from core.errors import PortError

log = logging.getLogger(__name__)
WIRE = 5  # below DEBUG: byte traces

MAX_DATAGRAM = 65536


def parse_udp_url(url: str) -> tuple[str, int]:
    """`udp://host:port` to (host, port), with an error a person can act on."""
    parts = urlsplit(url)
    if parts.scheme != "udp" or not parts.hostname or parts.port is None:
        raise PortError(f"{url!r}: expected udp://HOST:PORT, e.g. udp://192.168.0.100:52381")
    return parts.hostname, parts.port


class UdpPort:
    """One UDP peer as a byte stream with timeouts and byte counters."""

    def __init__(self, url: str, timeout: float | None = 0.1, local_port: int = 0,
                 local_host: str = "") -> None:
        host, port = parse_udp_url(url)
        self.url = url
        self.bytes_read = 0
        self.bytes_written = 0
        self.refused = 0  # ICMP port-unreachable seen: nothing listens at the peer
        self._timeout = timeout
        self._closed = False
        try:
            infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
            self.peer = infos[0][4]
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind((local_host, local_port))
            self.sock.connect(self.peer)
        except OSError as exc:
            raise PortError(f"{url}: cannot open UDP socket ({exc}); check the host name and that the "
                            f"local port {local_port or '(any)'} is free") from exc
        self.sock.setblocking(False)

    @property
    def local_address(self) -> tuple[str, int]:
        return self.sock.getsockname()[:2]

    def _recv(self) -> bytes | None:
        try:
            data = self.sock.recv(MAX_DATAGRAM)
        except BlockingIOError:
            return None
        except ConnectionRefusedError:
            self.refused += 1
            return None
        except OSError as exc:
            if self._closed:
                return None
            raise PortError(f"{self.url}: receive failed ({exc})") from exc
        self.bytes_read += len(data)
        if data and log.isEnabledFor(WIRE):
            log.log(WIRE, "%s < %s", self.url, data.hex(" "))
        return data

    def read(self, n: int = MAX_DATAGRAM) -> bytes:
        """One datagram (truncated to `n`), waiting at most the timeout; b"" if none came."""
        if self._closed:
            raise PortError(f"{self.url}: read after close")
        data = self._recv()
        if data is None and self._timeout != 0:
            try:
                select.select([self.sock], [], [], self._timeout)
            except (OSError, ValueError) as exc:
                raise PortError(f"{self.url}: socket went away ({exc})") from exc
            data = self._recv()
        return (data or b"")[:n]

    def read_available(self) -> bytes:
        """Every datagram already queued, concatenated, without waiting."""
        if self._closed:
            raise PortError(f"{self.url}: read after close")
        chunks = []
        while True:
            data = self._recv()
            if data is None:
                return b"".join(chunks)
            chunks.append(data)

    def write(self, data: bytes) -> int:
        if self._closed:
            raise PortError(f"{self.url}: write after close")
        if log.isEnabledFor(WIRE):
            log.log(WIRE, "%s > %s", self.url, bytes(data).hex(" "))
        try:
            n = self.sock.send(bytes(data))
        except ConnectionRefusedError:
            self.refused += 1  # an earlier datagram was refused; this one may still go out next time
            n = len(data)
        except OSError as exc:
            hint = "no route to the camera: check its IP address and network" \
                if exc.errno in (errno.ENETUNREACH, errno.EHOSTUNREACH) else "check the network"
            raise PortError(f"{self.url}: send failed ({exc}); {hint}") from exc
        self.bytes_written += n
        return n

    @property
    def in_waiting(self) -> int:
        """Bytes readable now (0 or more; exact count not needed by callers)."""
        if self._closed:
            return 0
        r, _, _ = select.select([self.sock], [], [], 0)
        return 1 if r else 0

    @property
    def timeout(self) -> float | None:
        return self._timeout

    @timeout.setter
    def timeout(self, t: float | None) -> None:
        self._timeout = t

    @property
    def baudrate(self) -> int:
        return 0

    def reset_input_buffer(self) -> None:
        if not self._closed:
            self.read_available()

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.sock.close()
        except OSError:
            pass

    def __enter__(self) -> "UdpPort":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"UdpPort({self.url!r})"


def open_udp(url: str, timeout: float | None = 0.1, **kwargs: Any) -> UdpPort:
    """`open_port`'s twin for udp:// URLs."""
    port = UdpPort(url, timeout=timeout, **kwargs)
    log.debug("opened %s from local %s:%s", url, *port.local_address)
    return port
