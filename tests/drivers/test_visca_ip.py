"""VISCA over IP: the driver and its UDP port against the fake camera on 127.0.0.1 (lockstep and real time)."""

from __future__ import annotations

import argparse
import math
import select
import socket

import pytest

from core.clock import RealClock, SimClock
from drivers.udp_port import UdpPort, parse_udp_url
from core.errors import PortError
from drivers.visca import codec
from drivers.visca.config import ViscaConfig
from drivers.visca.driver import ViscaPanTilt
from fakes.kinematics import EmptyWorld
from fakes.visca import serve
from fakes.visca.camera import FakeOptions
from fakes.visca.firmware import make_fake


class UdpRig:
    """Fake camera on a real UDP socket serviced in lockstep; `drop(datagram) -> bool` loses replies."""

    def __init__(self, dt: float = 0.005, drop=None, **config) -> None:
        self.dt, self.drop = dt, drop
        self.clock = SimClock()
        self.world = EmptyWorld()
        self.core = make_fake(self.world, FakeOptions(framing="ip"))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.url = f"udp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.cam = ViscaPanTilt(ViscaConfig(port=self.url, **config), self.clock, pump=self.pump)
        self.sent = 0

    def pump(self) -> None:
        now = self.clock.advance(self.dt)
        select.select([self.sock], [], [], 0.002)
        while True:
            try:
                data, peer = self.sock.recvfrom(65536)
            except BlockingIOError:
                break
            self.core.feed_from(data, now, peer)
        for pkt, peer in self.core.poll_to(now):
            if self.drop is not None and self.drop(pkt):
                continue
            self.sock.sendto(pkt, peer)
            self.sent += 1
        if self.cam._port is not None and self.sent:
            select.select([self.cam._port.sock], [], [], 0.002)

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.dt))):
            self.pump()
            self.cam.poll(self.clock.now())

    def close(self) -> None:
        self.cam.close()
        self.sock.close()


def test_udp_url_parsing_and_errors():
    assert parse_udp_url("udp://10.0.0.5:52381") == ("10.0.0.5", 52381)
    with pytest.raises(PortError, match="expected udp://HOST:PORT"):
        UdpPort("udp://nohost")


def test_ip_handshake_resets_sequence_and_moves():
    r = UdpRig()
    try:
        r.cam.open()
        assert r.core.resets == 1
        assert [x.name for x in r.core.received[:2]] == ["IF_Clear", "inquiry 09 00 02"]
        assert r.cam.info.details["model_id"] == 0x040D
        r.cam.move_to(math.radians(-30), math.radians(5))
        r.run(0.5)
        st = r.cam.position()
        assert st.pan == pytest.approx(math.radians(-30), abs=1e-3) and st.tilt == pytest.approx(math.radians(5), abs=1e-3)
        assert r.world.head.pan == pytest.approx(st.pan, abs=1e-3)
    finally:
        r.close()


def test_sequence_error_triggers_reset_and_the_command_still_runs():
    r = UdpRig()
    try:
        r.cam.open()
        r.run(0.05)
        r.core.last_seq = r.cam._session.seq + 1  # the camera believes it has seen our next number
        r.cam.move_to(math.radians(20), 0.0)
        r.run(0.5)
        assert r.core.resets == 2
        assert r.cam.position().pan == pytest.approx(math.radians(20), abs=1e-3)
    finally:
        r.close()


def test_lost_ack_is_retransmitted_with_the_same_number():
    dropped = []

    def drop(pkt: bytes) -> bool:  # lose the first ACK of socket 1 after the handshake
        if not dropped and r.cam.opened_for_test and pkt[8:] == bytes.fromhex("90 41 FF"):
            dropped.append(pkt)
            return True
        return False

    r = UdpRig(drop=drop, ack_timeout=0.1)
    r.cam.opened_for_test = False
    try:
        r.cam.open()
        r.cam.opened_for_test = True
        r.cam.move_to(math.radians(20), 0.0)
        r.run(0.6)
        assert dropped
        moves = [x for x in r.core.received if x.name == "AbsolutePosition"]
        assert len(moves) == 1  # the retransmission was recognised, not executed twice
        assert r.cam.position().pan == pytest.approx(math.radians(20), abs=1e-3)
        assert r.cam._session.errors == []
    finally:
        r.close()


def test_sequence_number_wraps_to_zero():
    r = UdpRig()
    try:
        r.cam.open()
        r.run(0.05)
        r.cam._session.seq = codec.SEQ_MAX - 1
        r.cam.move_to(math.radians(10), 0.0)
        r.run(0.5)
        assert r.cam._session.seq < 1000
        assert r.cam.position().pan == pytest.approx(math.radians(10), abs=1e-3)
    finally:
        r.close()


def _wait_for(cam: ViscaPanTilt, pred, timeout: float) -> bool:
    with cam.answered:
        return cam.answered.wait_for(lambda: pred(cam.position()), timeout=timeout)


@pytest.mark.parametrize("where", ["udp", "pty", "tcp"])
def test_real_mode_reader_thread_against_served_fake(where):
    args = argparse.Namespace(udp=0 if where == "udp" else None, tcp=0 if where == "tcp" else None,
                              pty=where == "pty", host="127.0.0.1", model="EVI-D100", no_ack=False, buffer_full=0)
    server = serve.make_server(args).start()
    cam = ViscaPanTilt(ViscaConfig(port=server.address), RealClock())
    try:
        cam.open()
        assert cam._thread is not None and cam._thread.is_alive()
        cam.move_to(math.radians(25), 0.0)
        assert _wait_for(cam, lambda st: abs(st.pan - math.radians(25)) < 1e-3 and not st.moving, 3.0)
        cam.move_rate(0.0, math.radians(20))
        assert _wait_for(cam, lambda st: st.tilt > math.radians(3), 3.0)
    finally:
        cam.close()
        server.stop()
    assert not cam._thread.is_alive()


def test_served_listener_binds_loopback_by_default():
    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    args = parser.parse_args(["--udp", "0"])
    server = serve.make_server(args)
    try:
        assert server.address.startswith("udp://127.0.0.1:")
    finally:
        server.stop()
