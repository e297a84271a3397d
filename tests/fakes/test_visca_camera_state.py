"""The fake VISCA camera behaves as one real camera (issue 10): one camera per fake whatever the transport,
several TCP clients at once, drive refused in standby, focus, pan-tilt limits, the inquiries an EVI-D100 answers."""

from __future__ import annotations

import argparse
import socket
import time

import pytest

from fakes.kinematics import EmptyWorld
from fakes.visca import serve
from fakes.visca.camera import FakeOptions
from fakes.visca.firmware import make_fake


def h(text: str) -> bytes:
    return bytes.fromhex(text)


def talk(core, hexes: str, now: float, until: float | None = None) -> list[bytes]:
    core.feed(h(hexes), now)
    return core.poll(now if until is None else until)


# ---- real TCP clients against `robot fake visca --tcp` ---------------------------------------

@pytest.fixture
def tcp_fake():
    args = argparse.Namespace(udp=None, tcp=0, pty=False, host="127.0.0.1", model="EVI-D100",
                              no_ack=False, buffer_full=0)
    server = serve.make_server(args).start()
    yield server
    server.stop()


def _connect(server) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", server.port), timeout=2.0)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def _replies(sock: socket.socket, count: int, timeout: float = 3.0) -> list[bytes]:
    """Read until `count` FF-terminated packets have come (or the timeout: then what came)."""
    buf = b""
    deadline = time.monotonic() + timeout
    while buf.count(b"\xff") < count and time.monotonic() < deadline:
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        try:
            chunk = sock.recv(4096)
        except socket.timeout:
            break
        if not chunk:
            break
        buf += chunk
    return [p + b"\xff" for p in buf.split(b"\xff")[:-1]]


def test_tcp_fake_keeps_power_and_position_when_the_client_hangs_up(tcp_fake):
    a = _connect(tcp_fake)
    a.sendall(h("81 01 06 02 18 14 00 00 09 00 00 00 00 00 FF"))  # pan +10 deg (D100: 0x0090)
    assert _replies(a, 2) == [h("90 41 FF"), h("90 51 FF")]
    a.sendall(h("81 01 04 00 03 FF"))  # standby
    assert _replies(a, 2) == [h("90 41 FF"), h("90 51 FF")]
    a.close()
    b = _connect(tcp_fake)  # a client library that opens one connection per command
    try:
        b.sendall(h("81 09 04 00 FF"))
        assert _replies(b, 1) == [h("90 50 03 FF")]  # still in standby
        b.sendall(h("81 09 06 12 FF"))
        assert _replies(b, 1) == [h("90 50 00 00 09 00 00 00 00 00 FF")]  # still at +10 deg
    finally:
        b.close()


def test_tcp_fake_serves_two_clients_at_once_each_getting_its_own_replies(tcp_fake):
    a, b = _connect(tcp_fake), _connect(tcp_fake)
    try:
        a.sendall(h("81 01 04 47 04 00 00 00 FF"))  # zoom to the optical tele end: takes a while
        assert _replies(a, 1) == [h("90 41 FF")]
        b.sendall(h("81 09 04 47 FF"))  # the other client sees the same camera zooming
        (zoom,) = _replies(b, 1)
        assert zoom[:2] == h("90 50") and len(zoom) == 7
        b.sendall(h("81 09 04 00 FF"))
        assert _replies(b, 1) == [h("90 50 02 FF")]
        assert _replies(a, 1) == [h("90 51 FF")]  # the zoom's completion goes to the client that asked
        assert _replies(b, 1, timeout=0.3) == []  # and to no one else
        b.sendall(h("81 09 04 47 FF"))
        assert _replies(b, 1) == [h("90 50 04 00 00 00 FF")]
    finally:
        a.close()
        b.close()


# ---- standby, focus, limits, inquiries on the core -------------------------------------------

def test_pan_tilt_drive_is_refused_while_powered_off():
    off = make_fake(EmptyWorld(), FakeOptions(powered=False))
    assert talk(off, "81 01 06 01 18 14 02 03 FF", 0.0, 0.05) == [h("90 41 FF"), h("90 61 41 FF")]
    off.poll(1.0)
    assert off.camera.pan.pos == 0.0 and not off.camera.pan.moving


def test_focus_manual_far_near_stop_direct_auto_and_one_push():
    core = make_fake(EmptyWorld(), FakeOptions(model="EVI-D100"))
    assert talk(core, "81 09 04 38 FF", 0.0, 0.01) == [h("90 50 02 FF")]          # auto focus at power-up
    assert talk(core, "81 01 04 08 03 FF", 0.1, 0.15) == [h("90 41 FF"), h("90 61 41 FF")]  # manual while AF
    assert talk(core, "81 01 04 38 03 FF", 0.2, 0.25) == [h("90 41 FF"), h("90 51 FF")]     # AF off
    assert talk(core, "81 09 04 38 FF", 0.3, 0.31) == [h("90 50 03 FF")]
    assert talk(core, "81 01 04 08 37 FF", 0.4, 0.45) == [h("90 41 FF"), h("90 51 FF")]     # near, speed 7
    core.poll(1.0)
    assert talk(core, "81 01 04 08 00 FF", 1.0, 1.05) == [h("90 41 FF"), h("90 51 FF")]     # stop
    (pos,) = talk(core, "81 09 04 48 FF", 1.1, 1.11)
    f = (pos[2] << 12) | (pos[3] << 8) | (pos[4] << 4) | pos[5]  # nibble-split focus position
    assert 0x1000 < f < 0x8400  # moved toward near, stopped before the end
    core.poll(2.0)
    assert talk(core, "81 09 04 48 FF", 2.0, 2.01) == [pos]  # stopped means stopped
    assert talk(core, "81 01 04 48 02 00 00 00 FF", 2.1, 2.11) == [h("90 41 FF")]           # direct 0x2000
    assert core.poll(5.0) == [h("90 51 FF")]
    assert talk(core, "81 09 04 48 FF", 5.0, 5.01) == [h("90 50 02 00 00 00 FF")]
    assert talk(core, "81 01 04 48 09 00 00 00 FF", 5.1, 5.11) == [h("90 60 02 FF")]        # beyond D100's 8400
    assert talk(core, "81 01 04 08 02 FF", 5.2, 5.25) == [h("90 41 FF"), h("90 51 FF")]     # far
    assert talk(core, "81 01 04 18 01 FF", 5.3, 5.35) == [h("90 41 FF"), h("90 51 FF")]     # one push AF
    assert core.camera.one_push_focus == 1
    assert talk(core, "81 01 04 38 02 FF", 5.4, 5.45) == [h("90 41 FF"), h("90 51 FF")]     # AF on again
    assert talk(core, "81 09 04 38 FF", 5.5, 5.51) == [h("90 50 02 FF")]


def test_pan_tilt_limit_set_narrows_the_range_and_limit_clear_restores_it():
    core = make_fake(EmptyWorld(), FakeOptions(model="EVI-D100"))
    # LimitSet UpRight corner at pan +10 deg (0x0090), tilt +5 deg (0x0048)
    assert talk(core, "81 01 06 07 00 01 00 00 09 00 00 00 04 08 FF", 0.0, 0.05) == [h("90 41 FF"), h("90 51 FF")]
    talk(core, "81 01 06 02 18 14 00 02 08 08 00 01 06 08 FF", 0.1, 0.15)  # ask +45 deg, +25 deg
    core.poll(2.0)
    assert talk(core, "81 09 06 12 FF", 2.0, 2.01) == [h("90 50 00 00 09 00 00 00 04 08 FF")]
    # LimitClear of that corner (7FFF 7FFF), then the same move goes all the way
    assert talk(core, "81 01 06 07 01 01 07 0F 0F 0F 07 0F 0F 0F FF", 2.1, 2.15) == [h("90 41 FF"), h("90 51 FF")]
    talk(core, "81 01 06 02 18 14 00 02 08 08 00 01 06 08 FF", 2.2, 2.25)
    core.poll(4.0)
    assert talk(core, "81 09 06 12 FF", 4.0, 4.01) == [h("90 50 00 02 08 08 00 01 06 08 FF")]
    assert talk(core, "81 01 06 07 01 01 00 00 00 00 00 00 00 00 FF", 4.1, 4.11) == [h("90 60 02 FF")]  # clear needs 7FFF
    off = make_fake(EmptyWorld(), FakeOptions(powered=False))
    assert talk(off, "81 01 06 07 00 01 00 00 09 00 00 00 04 08 FF", 0.0, 0.05) == [h("90 41 FF"), h("90 61 41 FF")]


@pytest.mark.parametrize("inquiry, answer", [
    ("81 09 04 22 FF", "90 50 00 00 00 00 FF"),   # camera ID
    ("81 09 04 35 FF", "90 50 00 FF"),            # WB auto
    ("81 09 04 39 FF", "90 50 00 FF"),            # AE full auto
    ("81 09 04 4B FF", "90 50 00 00 00 0B FF"),   # iris position
    ("81 09 04 4C FF", "90 50 00 00 00 01 FF"),   # gain position
    ("81 09 04 4A FF", "90 50 00 00 00 07 FF"),   # shutter position
    ("81 09 04 3F FF", "90 50 00 FF"),            # memory (last preset)
    ("81 09 04 17 FF", "90 50 00 FF"),            # keylock off
    ("81 09 04 33 FF", "90 50 03 FF"),            # backlight off
    ("81 09 06 06 FF", "90 50 03 FF"),            # datascreen off
    ("81 09 04 06 FF", "90 50 03 FF"),            # digital zoom off
])
def test_camera_inquiries_an_evi_d100_answers(inquiry, answer):
    core = make_fake(EmptyWorld(), FakeOptions(model="EVI-D100"))
    assert talk(core, inquiry, 0.0, 0.01) == [h(answer)]


def test_setting_commands_show_in_their_inquiries():
    core = make_fake(EmptyWorld(), None)
    for cmd, inq, ans in (("81 01 04 06 02 FF", "81 09 04 06 FF", "90 50 02 FF"),
                          ("81 01 04 33 02 FF", "81 09 04 33 FF", "90 50 02 FF"),
                          ("81 01 06 06 10 FF", "81 09 06 06 FF", "90 50 02 FF"),
                          ("81 01 04 35 01 FF", "81 09 04 35 FF", "90 50 01 FF"),
                          ("81 01 04 39 03 FF", "81 09 04 39 FF", "90 50 03 FF")):
        assert talk(core, cmd, 0.0, 0.05) == [h("90 41 FF"), h("90 51 FF")], cmd
        assert talk(core, inq, 0.1, 0.11) == [h(ans)], inq
