"""Byte streams by URL: one function turns a port string from a config into an open stream.

Built on pyserial's `serial_for_url`, so `/dev/ttyUSB0`, `socket://host:port`
(MobileSim's P2OS port 8101), `rfc2217://host:port`, `loop://` and `spy://`
all work, and a driver never knows which it got. Failures become one
`PortError` whose message names the port and the likely fix.
"""

from __future__ import annotations

import errno
import logging
import os
import socket
from typing import Any

import serial

from core.errors import PortError

log = logging.getLogger(__name__)
WIRE = 5  # below DEBUG: byte traces

DEFAULT_TIMEOUT = 0.1  # s, every read returns by then so nothing hangs
DEFAULT_WRITE_TIMEOUT = 1.0  # s, no write waits longer for a device that stopped taking bytes
_DRAIN_CHUNK = 65536  # bytes: the most read_available hands over per call


class Port:
    """A thin wrapper over a pyserial port that counts bytes and translates errors.

    The counters let the lockstep simulation runner wait until bytes written
    on one end of a pseudo-terminal have reached the other end (see
    `drivers.pty_pair.PtyPair.settle`), which keeps hardware-in-the-loop
    scenarios deterministic.

    Writes hand the bytes to the OS and return: no `flush()` (which is
    `tcdrain`, about 1 ms per byte at 9600 baud, and not bounded by the
    write timeout), so a stop is never stuck behind a draining command.
    Every write is bounded by `write_timeout` (a port opened without one
    gets DEFAULT_WRITE_TIMEOUT). Reads never change the port's timeout:
    `read()` blocks at most the timeout the port was opened with,
    `read_available()` asks only for what is already buffered.
    """

    def __init__(self, raw: serial.SerialBase, url: str) -> None:
        self.raw = raw
        self.url = url
        self.bytes_read = 0
        self.bytes_written = 0
        self._closed = False
        if getattr(raw, "write_timeout", 0) is None:  # an unbounded write could hold a stop back for ever
            raw.write_timeout = DEFAULT_WRITE_TIMEOUT

    def read(self, n: int = 4096) -> bytes:
        """Up to `n` bytes, waiting at most the port's timeout for the first."""
        try:
            data = self.raw.read(n)
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.url}: read failed ({exc}); was the cable pulled or the device reset?") from exc
        return self._got(data)

    def _got(self, data: bytes) -> bytes:
        self.bytes_read += len(data)
        if data and log.isEnabledFor(WIRE):
            log.log(WIRE, "%s < %s", self.url, data.hex(" "))
        return data

    def _read_buffered(self, n: int, waiting: int) -> bytes:
        """Up to `n` bytes that are already buffered, without waiting and without touching the timeout."""
        sock = getattr(self.raw, "_socket", None)
        try:
            if sock is not None:
                # socket:// reports in_waiting as 0 or 1 ("readable"): ask the socket itself, non-blocking
                try:
                    data = sock.recv(n, socket.MSG_DONTWAIT)
                except (BlockingIOError, InterruptedError):
                    return b""
                if not data:
                    raise serial.SerialException("socket disconnected")
                return self._got(data)
            # asking for no more than in_waiting reports, a read returns at once (serial, pty, loop://, rfc2217://)
            return self.read(min(n, waiting))
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.url}: read failed ({exc}); was the cable pulled or the device reset?") from exc

    def read_available(self) -> bytes:
        """Whatever is already buffered, without waiting (lockstep runners use this)."""
        try:
            n = self.raw.in_waiting
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.url}: port went away ({exc}); was the cable pulled?") from exc
        if n <= 0:
            return b""
        chunks: list[bytes] = []
        total = 0
        try:
            # Loop: rfc2217:// and socket:// hand over less than is buffered per call.
            while n > 0 and total < _DRAIN_CHUNK:
                data = self._read_buffered(_DRAIN_CHUNK - total, n)
                if not data:
                    break
                chunks.append(data)
                total += len(data)
                n = self.raw.in_waiting
        except (PortError, serial.SerialException, OSError) as exc:
            if not chunks:
                if isinstance(exc, PortError):
                    raise
                raise PortError(f"{self.url}: port went away ({exc}); was the cable pulled?") from exc
            # Hand over what arrived before the port died; the next call reports the failure.
        return b"".join(chunks)

    def write(self, data: bytes) -> int:
        """Hand `data` to the OS; returns once it is queued there (never drains), or raises by write_timeout."""
        if log.isEnabledFor(WIRE):
            log.log(WIRE, "%s > %s", self.url, bytes(data).hex(" "))
        try:
            n = self.raw.write(data)
        except serial.SerialTimeoutException as exc:
            raise PortError(f"{self.url}: write timed out after {self.raw.write_timeout} s ({exc}); the device is not "
                            "taking bytes (hung, wrong baud or flow control?)") from exc
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.url}: write failed ({exc}); was the cable pulled or the device reset?") from exc
        n = len(data) if n is None else n
        self.bytes_written += n
        return n

    def drain(self) -> None:
        """Wait until written bytes are on the wire (tcdrain). Only before a baud change, never per write."""
        try:
            self.raw.flush()
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.url}: drain failed ({exc}); was the cable pulled?") from exc

    @property
    def in_waiting(self) -> int:
        try:
            return int(self.raw.in_waiting)
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.url}: port went away ({exc})") from exc

    @property
    def baudrate(self) -> int:
        return int(getattr(self.raw, "baudrate", 0) or 0)

    @baudrate.setter
    def baudrate(self, baud: int) -> None:
        self.raw.baudrate = baud

    @property
    def timeout(self) -> float | None:
        return self.raw.timeout

    @timeout.setter
    def timeout(self, t: float | None) -> None:
        self.raw.timeout = t

    def reset_input_buffer(self) -> None:
        try:
            self.raw.reset_input_buffer()
        except (serial.SerialException, OSError, AttributeError):
            pass

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.raw.close()
        except (serial.SerialException, OSError):  # already dead: nothing to release
            pass

    def __enter__(self) -> "Port":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Port({self.url!r})"


def _hint(url: str, exc: BaseException) -> str:
    """Turn an open failure into the most likely fix, for a person at the bench."""
    err = getattr(exc, "errno", None)
    text = str(exc)
    is_local = "://" not in url
    # The errno, when pyserial kept it, decides; the path-existence guess is only for errno-less errors
    # (otherwise a permission error on an existing device would be reported as a missing one).
    known = err in (errno.EACCES, errno.EPERM, errno.EBUSY)
    if is_local and (err in (errno.ENOENT, errno.ENODEV, errno.ENXIO) or "No such file" in text
                     or (not known and "could not open port" in text and not os.path.exists(url))):
        return ("no such device: check the cable and the USB adapter, and `ls /dev/ttyUSB* /dev/ttyACM*` "
                "(the name can change after a replug; a /dev/serial/by-id/ path does not)")
    if err in (errno.EACCES, errno.EPERM) or "Permission denied" in text:
        return ("permission denied: add yourself to the dialout group "
                "(`sudo usermod -aG dialout $USER`, then log in again)")
    if err == errno.EBUSY or "busy" in text.lower() or "exclusively lock" in text:
        return "device busy: another program has it open (`fuser -v " + url + "`); close it and retry"
    if "Connection refused" in text or err == errno.ECONNREFUSED:
        return "connection refused: is the simulator or the fake device running and listening on that port?"
    if "timed out" in text:
        return "connection timed out: check the host address and that the device is on the network"
    if "Name or service not known" in text or "nodename nor servname" in text or err == socket.EAI_NONAME:
        return "unknown host name: check the host part of the URL (socket://host:port), or use an IP address"
    if "protocol" in text and "not known" in text:
        return ("unknown URL scheme: expected a device path (/dev/ttyUSB0) or socket://host:port, "
                "rfc2217://host:port, loop://, spy://")
    return "check the port name, the cable and that nothing else has the port open"


def open_port(url: str, baudrate: int = 9600, timeout: float | None = DEFAULT_TIMEOUT,
              write_timeout: float | None = DEFAULT_WRITE_TIMEOUT, exclusive: bool = True, **kwargs: Any) -> Port:
    """Open a byte stream from a port string.

    `url` is a device path (`/dev/ttyUSB0`) or any pyserial URL
    (`socket://127.0.0.1:8101`, `rfc2217://host:port`, `loop://`). Reads
    return after `timeout` seconds at most, so no caller can hang on a dead
    device, and writes give up after `write_timeout` (None means the default,
    never unbounded). Local serial devices are locked exclusively so two programs
    cannot fight over one robot.
    """
    if not url or not isinstance(url, str):
        raise PortError(f"{url!r}: empty port name; set the device's `port` key (e.g. /dev/ttyUSB0)")
    opts: dict[str, Any] = dict(baudrate=baudrate, timeout=timeout, write_timeout=write_timeout, **kwargs)
    if "://" not in url and exclusive:
        opts["exclusive"] = True
    try:
        raw = serial.serial_for_url(url, **opts)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise PortError(f"{url}: cannot open ({exc}); {_hint(url, exc)}") from exc
    log.debug("opened %s at %s baud", url, baudrate)
    return Port(raw, url)
