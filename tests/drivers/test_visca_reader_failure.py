"""Issue 9: any exception in the VISCA driver's I/O (not only a PortError) is re-raised from the next call,
naming the device, and the head is stopped. Before, the reader thread died and position() froze."""

from __future__ import annotations

import math
import threading

import pytest

from core.clock import RealClock
from core.errors import DeviceFailed
from drivers.transport import open_port
from drivers.visca.config import ViscaConfig
from drivers.visca.driver import ViscaPanTilt
from fakes.kinematics import EmptyWorld
from fakes.runner import RealTimeServer
from fakes.visca.camera import FakeOptions
from fakes.visca.firmware import make_fake
from flaky import FlakyPort, explode_on
from visca_rig import Rig


def test_lockstep_session_failure_is_raised_naming_the_device_and_the_head_stops():
    r = Rig()
    try:
        r.cam.open()
        r.cam.move_rate(math.radians(20), 0.0)
        r.run(0.3)
        assert r.camera.pan.moving
        explode_on(r.cam._session, b"BOOM")
        r.pair.write(b"BOOM")
        with pytest.raises(DeviceFailed, match="visca.*RuntimeError.*crafted"):
            r.run(0.05)  # lockstep: poll() itself reports it first
        with pytest.raises(DeviceFailed, match="visca") as info:
            r.cam.position()
        assert isinstance(info.value.cause, RuntimeError)
        with pytest.raises(DeviceFailed):
            r.cam.move_rate(0.1, 0.0)
        for _ in range(20):
            r.pump()
        assert not r.camera.pan.moving
    finally:
        r.close()


def test_reader_thread_non_port_error_is_raised_naming_the_device_and_the_head_stops():
    cams = []

    def core():
        cams.append(make_fake(EmptyWorld(), FakeOptions(model="EVI-D100")))
        return cams[-1]

    server = RealTimeServer(core, pty=True).start()
    port = FlakyPort(open_port(server.address, baudrate=9600, timeout=0.02))
    cam = ViscaPanTilt(ViscaConfig(port=server.address), RealClock(), port=port)
    tick = threading.Event()  # never set: its timed waits pace the polling below
    try:
        cam.open()
        cam.move_rate(math.radians(20), 0.0)
        head = cams[0].camera
        for _ in range(200):
            if head.pan.moving:
                break
            tick.wait(0.01)
        assert head.pan.moving
        port.armed = True
        with pytest.raises(DeviceFailed, match="visca.*ValueError") as info:
            for _ in range(300):  # the reader's next read raises (bounded: 3 s)
                cam.position()
                tick.wait(0.01)
        assert isinstance(info.value.cause, ValueError)
        for _ in range(200):  # the stop went out on the still-working port
            if not head.pan.moving:
                break
            tick.wait(0.01)
        assert not head.pan.moving
    finally:
        cam.close()
        server.stop()
