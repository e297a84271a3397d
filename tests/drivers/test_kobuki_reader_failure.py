"""Issue 9: any exception in the Kobuki's I/O (not only a PortError) is re-raised from the next call, naming
the device, and the base is stopped. Before, the reader thread died and state() froze with no error."""

from __future__ import annotations

import threading

import pytest

from core.clock import RealClock
from core.errors import DeviceFailed
from drivers.kobuki.config import KobukiConfig
from drivers.kobuki.driver import Kobuki
from drivers.transport import open_port
from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.kobuki.firmware import KobukiFakeOptions, KobukiFirmware
from fakes.runner import RealTimeServer
from flaky import FlakyPort, explode_on
from kobuki_rig import Rig


def test_lockstep_session_failure_is_raised_naming_the_device_and_the_base_stops():
    with Rig(options=KobukiFakeOptions(watchdog=None)) as rig:  # no firmware watchdog: only our stop halts it
        rig.run(0.5, lambda now: rig.driver.drive(0.3, 0.0) and False)
        assert rig.world.body.v == pytest.approx(0.3, abs=0.01)
        explode_on(rig.driver.session, b"BOOM")
        rig.pair.write(b"BOOM")
        rig.run(0.02)
        with pytest.raises(DeviceFailed, match="kobuki.*RuntimeError.*crafted") as info:
            rig.driver.state()
        assert isinstance(info.value.cause, RuntimeError) and info.value.device == "kobuki"
        with pytest.raises(DeviceFailed):
            rig.driver.drive(0.3, 0.0)
        for _ in range(100):
            rig.pump()
        last = [r for r in rig.fake.received if r.name == "base_control"][-1]
        assert last.fields == {"speed": 0, "radius": 0}
        assert rig.world.body.v == pytest.approx(0.0, abs=1e-6)


class _Base:
    """The fake base for the real-time server, kept so the test can see what it received."""

    def __init__(self) -> None:
        self.world = EmptyWorld(DiffDriveBody(wheel_base=0.23))
        self.firmware = KobukiFirmware(self.world, KobukiFakeOptions(watchdog=None))
        self._t: float | None = None

    def feed(self, data: bytes, now: float) -> None:
        self.firmware.feed(data, now)

    def poll(self, now: float) -> list[bytes]:
        if self._t is not None:
            self.world.step(now - self._t)
        self._t = now
        return self.firmware.poll(now)


def test_reader_thread_non_port_error_is_raised_naming_the_device_and_the_base_stops():
    bases: list[_Base] = []
    server = RealTimeServer(lambda: bases.append(_Base()) or bases[-1], pty=True).start()
    port = FlakyPort(open_port(server.address, baudrate=115200, timeout=0.05))
    drv = Kobuki(KobukiConfig(port=server.address, open_timeout=3.0), RealClock(), port=port)
    try:
        drv.open()
        assert drv.wait_until(lambda st: drv.drive(0.3, 0.0) or st.pose.x > 0.02, timeout=5.0)
        port.armed = True
        tick = threading.Event()  # never set: its timed wait paces the polling below
        with pytest.raises(DeviceFailed, match="kobuki.*ValueError") as info:
            for _ in range(300):  # the reader's next read raises (bounded: 3 s)
                drv.state()
                tick.wait(0.01)
        assert isinstance(info.value.cause, ValueError)
        fw = bases[0].firmware
        for _ in range(100):  # the stop was written on the still-working port; the fake reads it
            if [r for r in fw.received if r.name == "base_control"][-1].fields["speed"] == 0:
                break
            tick.wait(0.01)
        assert [r for r in fw.received if r.name == "base_control"][-1].fields == {"speed": 0, "radius": 0}
    finally:
        drv.close()
        server.stop()
