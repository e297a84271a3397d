"""PtyPair: bytes written on one end are readable on the other after settle(); hang_up looks like a pulled cable."""

from __future__ import annotations

import os
import time

import pytest

from core.errors import DeviceTimeout, PortError
from drivers.pty_pair import PtyPair

WAIT = 2.0


def test_slave_path_is_a_terminal_the_driver_opens_like_a_serial_port():
    with PtyPair() as pair:
        assert pair.slave_path.startswith("/dev/pts/") and os.path.exists(pair.slave_path)
        port = pair.open_driver_port(baudrate=57600, timeout=0.05)
        assert pair.driver_port is port and port.baudrate == 57600
        port.close()


def test_settle_makes_device_bytes_visible_to_a_non_blocking_driver_read():
    with PtyPair() as pair:
        port = pair.open_driver_port(timeout=0.05)
        payload = bytes(range(256)) * 4  # 1 KiB, binary: raw mode passes every byte unchanged
        for _ in range(20):  # every step must see everything written in that step
            pair.write(payload)
            pair.settle()
            got = port.read_available()
            assert got == payload
        assert pair.device_written == port.bytes_read == 20 * len(payload)


def test_settle_makes_driver_bytes_visible_to_the_device():
    with PtyPair() as pair:
        port = pair.open_driver_port(timeout=0.05)
        for i in range(20):
            msg = b"\xfa\xfb\x03" + bytes([i, 0x0d, 0x0a, 0x11, 0x13])  # CR, LF, XON, XOFF: no translation
            port.write(msg)
            pair.settle()
            assert pair.read() == msg
        assert pair.device_read == port.bytes_written == 20 * 8


def test_device_read_never_blocks_when_nothing_was_written():
    with PtyPair() as pair:
        pair.open_driver_port()
        t0 = time.monotonic()
        assert pair.read() == b""
        pair.settle(timeout=0.05)
        assert time.monotonic() - t0 < 1.0


def test_settle_is_bounded_when_the_driver_never_reads():
    with PtyPair() as pair:
        port = pair.open_driver_port()
        pair.write(b"x" * 100)
        pair.settle()
        port.close()  # driver gone: settle must not wait for it
        pair.write(b"y")
        t0 = time.monotonic()
        pair.settle(timeout=0.1)
        assert time.monotonic() - t0 < 1.0


def test_writing_to_a_pty_nobody_reads_times_out_instead_of_hanging():
    with PtyPair() as pair:
        pair.open_driver_port()
        t0 = time.monotonic()
        with pytest.raises(DeviceTimeout, match=f"{pair.slave_path}: nobody is reading"):
            pair.write(b"z" * (1 << 20))  # far beyond the kernel's pty buffer
        assert time.monotonic() - t0 < 1.0 + WAIT


def test_hang_up_makes_driver_reads_and_writes_fail_quickly_with_the_port_named():
    pair = PtyPair()
    port = pair.open_driver_port(timeout=10.0)  # a read that waited for the timeout would be unmistakable
    pair.write(b"last words")
    pair.settle()
    assert port.read_available() == b"last words"
    pair.hang_up()
    t0 = time.monotonic()
    with pytest.raises(PortError, match=pair.slave_path):
        port.read(10)
    with pytest.raises(PortError, match=pair.slave_path):
        port.write(b"stop")
    assert time.monotonic() - t0 < 5.0  # failed at once, not after the 10 s read timeout (a deadline, not a speed claim)
    port.close()


def test_after_close_the_device_end_refuses_writes_and_reads_empty():
    pair = PtyPair()
    pair.close()
    pair.close()
    with pytest.raises(PortError, match="pty closed"):
        pair.write(b"x")
    assert pair.read() == b""
    pair.settle()  # returns at once on a closed pair
