"""A pymavlink `mavutil` connection (UDP/TCP connection strings) as a byte stream a runner can drive.

Serial ports, ptys and pyserial URLs are plain `drivers.transport.Port`s; for
`udpin:`, `udpout:`, `tcp:` ... the driver takes from mavutil only the
transport it builds, its raw `recv()`/`write()` and its file descriptor, so
its globals, its own parser and its print() calls stay out of the way (docs
style.md, pymavlink lesson). The driver frames and decodes the bytes itself
(drivers.mavlink_pwm.codec). `MavutilLink` offers what `drivers.runner`
uses of a `Port`: `read(n)` bounded by `timeout`, `read_available()`,
`write()`, `url`, `closed`, `close()`.
"""

from __future__ import annotations

import logging
import select

from core.errors import PortError

log = logging.getLogger(__name__)


class MavutilLink:
    """A UDP or TCP connection built by `pymavlink.mavutil.mavlink_connection` from a connection string."""

    def __init__(self, url: str, source_system: int, source_component: int, timeout: float = 0.05) -> None:
        from pymavlink import mavutil  # lazy: serial users never import it

        self.url = url
        self.timeout = timeout  # s: the longest read() blocks
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=source_system,
                                                   source_component=source_component,
                                                   dialect="ardupilotmega", autoreconnect=False)
        except (OSError, ValueError) as exc:
            raise PortError(f"{url}: cannot open ({exc}); check the connection string "
                            f"(udpin:0.0.0.0:14550, udpout:HOST:14550, tcp:HOST:5760) and that the "
                            f"board or simulator is listening") from exc
        self._closed = False

    def _fd(self) -> int:
        return self.conn.port.fileno()

    @property
    def closed(self) -> bool:
        return self._closed

    def read(self, n: int = 65536) -> bytes:
        """What arrives within `timeout` s (b"" if nothing; `n` is ignored: a datagram is read whole)."""
        return self._read(self.timeout)

    def _read(self, timeout: float) -> bytes:
        if self._closed:
            raise PortError(f"{self.url}: link closed")
        try:
            r, _, _ = select.select([self._fd()], [], [], max(0.0, timeout))
            if not r:
                return b""
            data = self.conn.recv(65536)
        except (OSError, ValueError) as exc:
            raise PortError(f"{self.url}: read failed ({exc}); did the board or network go away?") from exc
        if isinstance(data, str):  # mavutil returns "" when nothing was waiting
            data = data.encode("latin-1")
        if not data and self.url.startswith("tcp"):
            # a readable TCP socket with no data is the peer closing
            raise PortError(f"{self.url}: connection closed by the board or simulator")
        return bytes(data)

    def read_available(self) -> bytes:
        out = b""
        while True:
            chunk = self._read(0.0)
            if not chunk:
                return out
            out += chunk

    def write(self, data: bytes) -> None:
        if self._closed:
            raise PortError(f"{self.url}: link closed")
        try:
            self.conn.write(data)
        except (OSError, ValueError) as exc:
            raise PortError(f"{self.url}: write failed ({exc})") from exc

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.conn.close()
        except OSError:
            pass
