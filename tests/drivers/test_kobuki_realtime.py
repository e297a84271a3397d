"""REAL mode: the driver's reader thread against the fake served in real time (pty and TCP), RealClock."""

from __future__ import annotations

import argparse
import threading

import pytest

from core.clock import RealClock
from core.errors import DeviceFailed, PortError
from drivers.kobuki.config import KobukiConfig
from drivers.kobuki.driver import Kobuki
from fakes.kobuki import serve


def _server(*argv):
    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    return serve.make_server(parser.parse_args(list(argv)))


def test_reader_thread_drives_the_fake_on_a_pty_and_sees_the_pty_close():
    server = _server("--pty").start()
    try:
        drv = Kobuki(KobukiConfig(port=server.address, open_timeout=3.0), RealClock())
        drv.open()
        assert drv.info.firmware == "1.2.0"
        assert drv._runner is not None and drv._runner.failure is None
        t_open = drv.state().timestamp

        def moving(st):
            drv.drive(0.3, 0.0)  # the loop's tick, called on every packet
            return st.pose.x > 0.05

        assert drv.wait_until(moving, timeout=5.0)
        assert drv.state().timestamp > t_open
        server.stop()  # the cable is pulled: the pty goes away
        tick = threading.Event()  # never set: its timed wait paces the polling below
        with pytest.raises(DeviceFailed, match="kobuki") as info:
            for _ in range(300):  # the reader thread notices within its read timeout (bounded: 3 s)
                drv.state()
                tick.wait(0.01)
        assert isinstance(info.value.cause, PortError)
        drv.close()
        assert drv._runner.closed
    finally:
        server.stop()


def test_tcp_fake_reconnect_after_the_server_restarts():
    server = _server("--tcp", "0")
    port = server.port
    server.start()
    cfg = KobukiConfig(port=f"socket://127.0.0.1:{port}", open_timeout=3.0, reconnect=True,
                       reconnect_max_interval=0.4)
    drv = Kobuki(cfg, RealClock())
    try:
        drv.open()
        first = drv.state().timestamp
        server.stop()
        assert drv.wait_until(lambda st: not drv.alive, timeout=3.0)
        server = _server("--tcp", str(port)).start()
        assert drv.wait_until(lambda st: drv.alive and st.timestamp > first + 0.3, timeout=5.0)
        drv.drive(0.1, 0.0)  # works again
    finally:
        drv.close()
        server.stop()


def test_reader_thread_silent_device_times_out_and_sends_nothing():
    from core.errors import DeviceTimeout
    from drivers.pty_pair import PtyPair

    with PtyPair() as pair:
        drv = Kobuki(KobukiConfig(port=pair.slave_path, open_timeout=0.3), RealClock())
        with pytest.raises(DeviceTimeout, match="no feedback"):
            drv.open()
        assert pair.read() == b""
        assert drv._runner is not None and drv._runner.closed


def test_open_can_be_retried_once_the_base_is_switched_on():
    server = _server("--tcp", "0")
    port = server.port
    server.stop()  # nobody listening yet
    drv = Kobuki(KobukiConfig(port=f"socket://127.0.0.1:{port}", open_timeout=2.0), RealClock())
    with pytest.raises(PortError, match="connection refused"):
        drv.open()
    server = _server("--tcp", str(port)).start()
    try:
        drv.open()
        assert drv.info.firmware == "1.2.0"
    finally:
        drv.close()
        server.stop()
