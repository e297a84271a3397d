"""Pseudo-terminal pairs: a fake device on the master end, the real driver on the slave end.

The driver opens `slave_path` through `open_port` exactly as it would open
/dev/ttyUSB0. The fake reads and writes the master file descriptor.

Linux delivers pty writes to the other end asynchronously (a kernel work
queue), so a reader that polls straight after a write can miss bytes. The
lockstep simulation needs every byte written in one step to be readable in
the same step, so `settle()` waits (bounded) until the kernel reports the
bytes on the other end. Counting is done here for the device side and by
`Port` for the driver side.
"""

from __future__ import annotations

import fcntl
import os
import select
import struct
import termios
import time
import tty

from core.errors import DeviceTimeout, PortError
from drivers.transport import Port, open_port


def _fionread(fd: int) -> int:
    buf = fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0")
    return struct.unpack("i", buf)[0]


class PtyPair:
    """A raw pseudo-terminal; the device side is the master fd, the driver side the slave path."""

    def __init__(self) -> None:
        self.master_fd, self._slave_fd = os.openpty()
        tty.setraw(self._slave_fd)
        tty.setraw(self.master_fd)
        os.set_blocking(self.master_fd, False)
        self.slave_path = os.ttyname(self._slave_fd)
        self.device_written = 0
        self.device_read = 0
        self.driver_port: Port | None = None
        self._closed = False

    # ---- driver side ---------------------------------------------------
    def open_driver_port(self, baudrate: int = 9600, timeout: float | None = 0.1) -> Port:
        """Open the slave end as a driver would; remembered so `settle` can count its bytes."""
        self.driver_port = open_port(self.slave_path, baudrate=baudrate, timeout=timeout, exclusive=False)
        return self.driver_port

    # ---- device side ---------------------------------------------------
    def write(self, data: bytes) -> int:
        """Write from the device end; never blocks for long (the pty buffer is ~4 KiB+)."""
        if self._closed:
            raise PortError(f"{self.slave_path}: pty closed")
        view = memoryview(bytes(data))
        total = 0
        deadline = time.monotonic() + 1.0
        while total < len(view):
            try:
                total += os.write(self.master_fd, view[total:])
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise DeviceTimeout(f"{self.slave_path}: nobody is reading the pty") from None
                select.select([], [self.master_fd], [], 0.01)
            except OSError as exc:
                raise PortError(f"{self.slave_path}: device side write failed ({exc})") from exc
        self.device_written += total
        return total

    def read(self, n: int = 65536) -> bytes:
        """Whatever the driver has written so far, without waiting."""
        if self._closed:
            return b""
        try:
            data = os.read(self.master_fd, n)
        except BlockingIOError:
            return b""
        except OSError:  # EIO: slave side has no opener right now
            return b""
        self.device_read += len(data)
        return data

    def settle(self, timeout: float = 0.5) -> None:
        """Wait until all bytes written so far on either end are readable on the other end.

        Bounded by `timeout` (real seconds); after that the caller goes on, so
        a dead peer can never hang the simulation.
        """
        deadline = time.monotonic() + timeout
        while not self._closed:
            ok = True
            port = self.driver_port
            if port is not None and not port.closed:
                pending_to_driver = self.device_written - port.bytes_read
                try:
                    if pending_to_driver > 0 and _fionread(self._slave_fd) < pending_to_driver:
                        ok = False
                except OSError:
                    pass
                pending_to_device = port.bytes_written - self.device_read
                try:
                    if pending_to_device > 0 and _fionread(self.master_fd) < pending_to_device:
                        ok = False
                except OSError:
                    pass
            if ok or time.monotonic() > deadline:
                return
            time.sleep(0)  # yield to the kernel's tty worker

    def hang_up(self) -> None:
        """Close the device end, as when a cable is pulled: the driver's reads fail or see nothing."""
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for fd in (self.master_fd, self._slave_fd):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "PtyPair":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
