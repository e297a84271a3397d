"""open_port by URL: loop://, a pseudo-terminal, socket:// to a real local server, and the open-failure hints."""

from __future__ import annotations

import errno
import os
import select
import socket
import threading
import time

import pytest
import serial

from core.errors import PortError
from drivers.pty_pair import PtyPair
from drivers.transport import _hint, open_port

WAIT = 2.0


class TcpDevice:
    """A device on 127.0.0.1 (as MobileSim serves P2OS on 8101).

    It answers the client's first message with `greeting` (then hangs up if
    asked to) and echoes everything after that upper-cased. It speaks only
    after the client does because pyserial's socket:// open() discards
    whatever has already arrived (it resets the input buffer).
    """

    def __init__(self, greeting: bytes = b"", hang_up_after_greeting: bool = False) -> None:
        self.srv = socket.create_server(("127.0.0.1", 0))
        self.port = self.srv.getsockname()[1]
        self.greeting = greeting
        self.hang_up = hang_up_after_greeting
        self.received = bytearray()
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    @property
    def url(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    def _serve(self) -> None:
        self.srv.settimeout(WAIT)
        try:
            conn, _ = self.srv.accept()
        except OSError:
            return
        with conn:
            conn.settimeout(WAIT)
            first = True
            while True:
                try:
                    data = conn.recv(4096)
                except OSError:
                    break
                if not data:
                    break
                self.received += data
                if first:
                    first = False
                    conn.sendall(self.greeting)
                    if self.hang_up:
                        break
                    continue
                conn.sendall(data.upper())
        self.done.set()

    def close(self) -> None:
        self.srv.close()


def _read_exactly(port, n: int, deadline: float = WAIT) -> bytes:
    out = b""
    end = time.monotonic() + deadline
    while len(out) < n and time.monotonic() < end:
        out += port.read(n - len(out))
    return out


def test_loop_url_round_trips_and_counts_bytes():
    with open_port("loop://", timeout=0.05) as p:
        assert p.write(b"\xfa\xfb\x03hello") == 8
        assert p.in_waiting == 8
        assert p.read(3) == b"\xfa\xfb\x03"
        assert p.read_available() == b"hello"
        assert p.read_available() == b""
        assert (p.bytes_written, p.bytes_read) == (8, 8)
    assert p.closed


def test_a_read_with_nothing_to_read_returns_empty_by_the_timeout_never_hangs():
    with open_port("loop://", timeout=0.05) as p:
        t0 = time.monotonic()
        assert p.read(100) == b""
        assert time.monotonic() - t0 < 1.0
        p.timeout = 0.0
        assert p.timeout == 0.0 and p.read(1) == b""


def test_pty_slave_opens_like_a_serial_device_at_the_given_baud():
    with PtyPair() as pair:
        with open_port(pair.slave_path, baudrate=38400, timeout=0.05, exclusive=False) as p:
            assert p.baudrate == 38400
            p.baudrate = 115200
            assert p.baudrate == 115200
            os.write(pair.master_fd, b"\x81\x90\x50\xff")
            assert _read_exactly(p, 4) == b"\x81\x90\x50\xff"
            p.write(b"\x88\x01")
            got = b""
            end = time.monotonic() + WAIT
            while len(got) < 2 and time.monotonic() < end:
                got += pair.read()
                pair.settle(0.05)
            assert got == b"\x88\x01"


def test_socket_url_talks_to_a_local_tcp_device():
    dev = TcpDevice(greeting=b"SYNC")
    try:
        with open_port(dev.url, timeout=0.05) as p:
            p.write(b"hi")
            assert _read_exactly(p, 4) == b"SYNC"
            p.write(b"ping")
            assert _read_exactly(p, 4) == b"PING"
        assert dev.done.wait(WAIT) and bytes(dev.received) == b"hiping"
    finally:
        dev.close()


def test_read_available_on_a_socket_drains_everything_buffered_not_one_byte():
    # pyserial's socket:// reports in_waiting as 1 for "readable"; the drain must not stop there.
    dev = TcpDevice(greeting=bytes(range(200)))
    try:
        with open_port(dev.url, timeout=0.01) as p:
            p.write(b"hi")
            ready, _, _ = select.select([p.raw.fileno()], [], [], WAIT)
            assert ready
            first = p.read_available()
            assert len(first) > 1  # one loopback segment: all 200 bytes are buffered together
            rest = _read_exactly(p, 200 - len(first))
            assert first + rest == bytes(range(200))
            assert p.timeout == 0.01  # restored after the non-blocking drain
            assert p.bytes_read == 200
    finally:
        dev.close()


def test_a_peer_that_hangs_up_makes_reads_fail_with_the_port_named():
    dev = TcpDevice(greeting=b"bye", hang_up_after_greeting=True)
    try:
        with open_port(dev.url, timeout=0.05) as p:
            p.write(b"hi")
            assert _read_exactly(p, 3) == b"bye"
            with pytest.raises(PortError, match=f"{dev.url}: read failed.*cable"):
                for _ in range(40):  # the FIN arrives within a few reads
                    p.read(10)
    finally:
        dev.close()


def test_connection_refused_names_the_url_and_says_to_start_the_simulator():
    s = socket.create_server(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nobody listens there now
    for scheme in ("socket", "rfc2217"):
        with pytest.raises(PortError) as e:
            open_port(f"{scheme}://127.0.0.1:{port}")
        msg = str(e.value)
        assert msg.startswith(f"{scheme}://127.0.0.1:{port}: cannot open") and "simulator" in msg


def test_missing_device_names_the_port_and_says_check_the_cable_and_ls():
    with pytest.raises(PortError) as e:
        open_port("/dev/ttyUSB_nonexistent")
    msg = str(e.value)
    assert msg.startswith("/dev/ttyUSB_nonexistent: cannot open") and "cable" in msg and "ls /dev/ttyUSB*" in msg
    assert isinstance(e.value, OSError)


def test_a_port_held_by_another_program_is_reported_busy():
    with PtyPair() as pair:
        with open_port(pair.slave_path, exclusive=True):
            with pytest.raises(PortError) as e:
                open_port(pair.slave_path, exclusive=True)
    assert pair.slave_path in str(e.value) and "another program" in str(e.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may open any file")
def test_permission_denied_on_a_real_file_mentions_dialout(tmp_path):
    f = tmp_path / "ttyFAKE"
    f.write_bytes(b"")
    f.chmod(0)
    with pytest.raises(PortError, match="dialout"):
        open_port(str(f))


def test_hints_for_errors_pyserial_raises_on_a_real_robot():
    # The exceptions as pyserial's serialposix builds them (errno first, then its message).
    eacces = serial.SerialException(errno.EACCES, "could not open port /dev/ttyUSB0: [Errno 13] Permission denied: "
                                                  "'/dev/ttyUSB0'")
    assert "dialout" in _hint("/dev/ttyUSB0", eacces) and "usermod" in _hint("/dev/ttyUSB0", eacces)
    ebusy = serial.SerialException(errno.EBUSY, "could not open port /dev/ttyUSB0: [Errno 16] Device or resource busy")
    assert "another program" in _hint("/dev/ttyUSB0", ebusy) and "fuser -v /dev/ttyUSB0" in _hint("/dev/ttyUSB0", ebusy)
    assert "timed out" in _hint("socket://10.0.0.9:8101", serial.SerialException(
        "Could not open port socket://10.0.0.9:8101: timed out"))
    assert "network" in _hint("socket://10.0.0.9:8101", serial.SerialException("timed out"))


def test_bad_urls_say_what_was_expected():
    with pytest.raises(PortError, match="empty port name"):
        open_port("")
    with pytest.raises(PortError, match=r"nope://x: cannot open.*unknown URL scheme.*socket://"):
        open_port("nope://x")
    with pytest.raises(PortError, match=r"unknown host name"):
        open_port("socket://no-such-host.invalid:8101")


def test_write_and_read_after_close_raise_port_errors():
    p = open_port("loop://")
    p.close()
    p.close()
    with pytest.raises(PortError, match="loop://: write failed"):
        p.write(b"x")
    with pytest.raises(PortError, match="loop://"):
        p.read(1)


# ---- writes that do not drain, reads that do not reconfigure (issue 9 part 4) ---------------------------


def test_writes_hand_bytes_to_the_os_and_never_drain(tmp_path):
    # pyserial's spy:// logs every call on the real port; flush() is tcdrain: ~1 ms per byte at 9600 baud
    log_file = tmp_path / "spy.txt"
    with PtyPair() as pair:
        with open_port(f"spy://{pair.slave_path}?file={log_file}", timeout=0.05) as p:
            for i in range(20):
                p.write(bytes([0xFA, 0xFB, 3, i, 0, i]))
            pair.settle()
            got = b""
            for _ in range(100):
                got += pair.read()
                if len(got) >= 120:
                    break
                time.sleep(0.001)
            assert len(got) == 120 and p.bytes_written == 120
    text = log_file.read_text()
    assert text.count(" TX ") == 20 and "flush" not in text


def test_reads_never_reconfigure_the_port(monkeypatch):
    with PtyPair() as pair:
        p = pair.open_driver_port(timeout=0.05)
        calls = []
        real = p.raw._reconfigure_port
        monkeypatch.setattr(p.raw, "_reconfigure_port", lambda *a, **k: (calls.append(a), real(*a, **k)))
        for i in range(50):
            pair.write(bytes([i]) * 7)
            pair.settle()
            assert p.read_available() == bytes([i]) * 7
        pair.write(b"xyz")
        assert _read_exactly(p, 3) == b"xyz"
        assert calls == [] and p.timeout == 0.05  # tcgetattr/tcsetattr never ran for a read
        p.close()


def test_every_write_is_bounded_even_when_opened_without_a_write_timeout():
    from drivers.transport import DEFAULT_WRITE_TIMEOUT

    with PtyPair() as pair:  # nobody reads the device end: the pty fills up and the write cannot finish
        p = open_port(pair.slave_path, timeout=0.05, write_timeout=None, exclusive=False)
        assert p.raw.write_timeout == DEFAULT_WRITE_TIMEOUT
        outcome: list[BaseException] = []

        def write_a_lot() -> None:
            try:
                p.write(b"\x00" * (4 << 20))
            except BaseException as exc:  # noqa: BLE001 - handed to the test thread
                outcome.append(exc)

        t = threading.Thread(target=write_a_lot, daemon=True)
        t.start()
        t.join(DEFAULT_WRITE_TIMEOUT + 5.0)
        assert not t.is_alive(), "an unbounded write hung"
        assert len(outcome) == 1 and isinstance(outcome[0], PortError)
        assert f"{pair.slave_path}: write timed out after {DEFAULT_WRITE_TIMEOUT} s" in str(outcome[0])
        p.close()
