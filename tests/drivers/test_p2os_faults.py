"""P2OS faults: pulled cable, silent device, baud mismatch, random bytes, truncated packets, frozen stream."""

from __future__ import annotations

import logging
import random
import time

import pytest

from core.errors import DeviceTimeout, PortError
from drivers.p2os.codec import Cmd, encode
from drivers.runner import lockstep
from fakes.p2os.firmware import FakeP2OSConfig
from p2os_rig import Rig


def test_cable_pulled_mid_run_raises_port_error() -> None:
    with Rig() as rig:
        rig.driver.open()
        rig.run(0.5, each=lambda: rig.driver.drive(0.2, 0.0))
        rig.link.hang_up()
        with pytest.raises(PortError) as err:
            for _ in range(200):  # bounded: the keep-alive or the next drive() hits the dead pty
                rig.clock.advance(rig.dt)
                rig.driver.poll(rig.clock.now())
                rig.driver.drive(0.2, 0.0)
        assert rig.pair.slave_path in str(err.value)
        with pytest.raises(PortError):  # recorded: every later call says so too
            rig.driver.state()
        rig.driver.close()  # still closes cleanly


def test_device_that_never_answers_times_out_after_every_baud() -> None:
    with Rig(fake=FakeP2OSConfig(answers_sync=False)) as rig:
        with pytest.raises(DeviceTimeout) as err:
            rig.driver.open()
        msg = str(err.value)
        assert rig.pair.slave_path in msg and "9600, 38400, 19200, 115200, 57600" in msg
        tries = rig.config.sync_tries
        syncs = [r for r in rig.core.received if r.number == 0]
        assert len(syncs) == tries  # heard at the fake's own rate (9600) ...
        # each rate's CLOSE goes out at that rate, before the line changes: the fake hears the 9600 one as a
        # command, the others as line noise (the last one is sent as the driver gives up, nobody reads it)
        assert [r.number for r in rig.core.received] == [0] * tries + [int(Cmd.CLOSE)]  # CLOSE is command 2
        assert rig.core.deframer.noise == 3 * (tries * 6 + 6) + tries * 6
        assert 7.5 <= rig.clock.now() <= 7.5 + 0.2  # 5 rates x 3 tries x 0.5 s, on the injected clock


def test_baud_mismatch_falls_back_to_the_robots_rate() -> None:
    with Rig(fake=FakeP2OSConfig(baud=38400)) as rig:
        rig.driver.open()
        assert rig.driver.identity()["baud"] == "38400"
        assert rig.port.baudrate == 38400
        assert rig.core.deframer.noise > 0 or rig.core.received  # what went at 9600 was line noise to it
        rig.run(0.5)
        assert rig.driver.state().motors_enabled


def test_without_fallback_a_baud_mismatch_is_a_clear_timeout() -> None:
    with Rig(fake=FakeP2OSConfig(baud=19200), baud_fallback=False) as rig:
        with pytest.raises(DeviceTimeout, match="tried 9600,"):
            rig.driver.open()


def test_random_bytes_between_packets_are_skipped() -> None:
    rng = random.Random(7)
    with Rig() as rig:
        rig.driver.open()

        def noise() -> None:
            if rng.random() < 0.3:
                rig.pair.write(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))))

        t0 = rig.driver.state().timestamp
        rig.run(3.0, each=lambda: (noise(), rig.driver.drive(0.2, 0.0)))
        st = rig.driver.state()
        assert st.timestamp > t0 + 2.5  # SIPs kept coming through the noise
        assert rig.driver._session.parser.skipped > 0
        assert st.pose.x > 0.2 and not rig.driver.lost


def test_truncated_packets_then_resync() -> None:
    with Rig() as rig:
        rig.driver.open()
        half_sip = bytes.fromhex("fa fb 56 32 00 00 00 00 00 00 00 00 00 00 82 00 00")
        rig.pair.write(half_sip)
        rig.pair.write(encode(Cmd.SYNC0)[:4])  # another one, cut after its type byte
        rig.run(0.2)
        t = rig.driver.state().timestamp
        rig.run(0.5)
        assert rig.driver.state().timestamp > t
        assert rig.driver._session.parser.bad_checksums + rig.driver._session.parser.skipped > 0


def test_frozen_stream_stops_motors_then_raises() -> None:
    with Rig(lost_after=2.0) as rig:
        rig.driver.open()
        rig.run(1.5, each=lambda: rig.driver.drive(0.3, 0.0))
        rig.core.silent = True
        frozen_at = rig.driver.state().timestamp
        with pytest.raises(DeviceTimeout, match="no SIP"):
            rig.run(3.0, each=lambda: rig.driver.drive(0.3, 0.0))
        assert rig.driver._state.timestamp == frozen_at  # timestamps stopped advancing
        assert rig.core.commands("VEL")[-1].value == 0  # the driver commanded a stop
        assert rig.world.body.v == 0.0
        assert rig.clock.now() - frozen_at < 2.0 + 0.2


def test_frozen_stream_with_reconnect_recovers(caplog) -> None:
    caplog.set_level(logging.INFO, logger="drivers.p2os")
    with Rig(lost_after=1.0, reconnect=True, reconnect_backoff=0.5, sync_timeout=0.3) as rig:
        rig.driver.open()
        rig.run(0.5)
        rig.core.silent = True
        rig.run(2.0)
        assert rig.driver.lost
        rig.core.silent = False  # the controller comes back, still in its open session
        rig.run(3.0)
        assert not rig.driver.lost
        t = rig.driver.state().timestamp
        rig.run(0.5, each=lambda: rig.driver.drive(0.2, 0.0))
        assert rig.driver.state().timestamp > t and rig.core.motors_enabled
        assert rig.core.commands("CLOSE")  # it closed the stale session before re-syncing
        # reconnecting: the loop reports a silent base once (SafetyStop); the session's side of it is INFO
        said = [r for r in caplog.records if "no SIP" in r.getMessage()]
        assert len(said) == 2 and all(r.levelno == logging.INFO for r in said)


def test_robot_left_open_by_a_crashed_client() -> None:
    with Rig() as rig:
        rig.driver.open()
        rig.run(0.5)
        # a new driver on the same line: the robot is still open and streaming SIPs
        from drivers.p2os.driver import P2OS
        again = P2OS(rig.config, rig.clock, port=rig.port, runner=lockstep(rig.pump), name="again")
        again.open()
        assert again.identity()["subclass"] == "p3dx-sh"
        assert again.state().motors_enabled


def test_cable_pulled_in_real_mode_is_seen_by_the_reader_thread() -> None:
    import threading

    from core.clock import RealClock
    from drivers.p2os.config import P2OSConfig
    from drivers.p2os.driver import P2OS
    from fakes.p2os.serve import SteppingCore
    from fakes.runner import RealTimeServer

    server = RealTimeServer(lambda: SteppingCore(FakeP2OSConfig()), pty=True).start()
    drv = P2OS(P2OSConfig(port=server.address), RealClock())  # opens the port itself, like on a robot
    try:
        drv.open()
        server.stop()  # pulls the cable: the pty's device end closes
        wake = threading.Event()
        deadline = time.monotonic() + 5.0
        with pytest.raises((PortError, DeviceTimeout)) as err:
            while time.monotonic() < deadline:
                drv.drive(0.1, 0.0)
                wake.wait(0.02)
        assert server.address in str(err.value)
    finally:
        drv.close()
        server.stop()


def test_reconnect_with_backoff_in_real_mode() -> None:
    import threading

    from core.clock import RealClock
    from drivers.p2os.config import P2OSConfig
    from drivers.p2os.driver import P2OS
    from fakes.p2os.serve import SteppingCore
    from fakes.runner import RealTimeServer

    core = SteppingCore(FakeP2OSConfig())
    server = RealTimeServer(lambda: core, pty=True).start()
    cfg = P2OSConfig(port=server.address, stale_after=0.2, lost_after=0.4, reconnect=True, reconnect_backoff=0.1,
                     reconnect_backoff_max=0.2, sync_timeout=0.1, sync_tries=1, baud_fallback=False)
    drv = P2OS(cfg, RealClock())
    wake = threading.Event()

    def wait_for(cond, limit: float) -> bool:
        deadline = time.monotonic() + limit
        while not cond():
            if time.monotonic() > deadline:
                return False
            wake.wait(0.02)
        return True

    try:
        drv.open()
        core.core.silent = True  # the controller freezes
        assert wait_for(lambda: drv.lost, 3.0)
        drv.drive(0.2, 0.0)  # while reconnecting: returns at once, sends nothing
        core.core.silent = False
        assert wait_for(lambda: not drv.lost, 5.0)
        t = drv.state().timestamp
        assert wait_for(lambda: drv.state().timestamp > t, 2.0)
        assert core.core.commands("CLOSE")  # the stale open session was closed before re-syncing
    finally:
        drv.close()
        server.stop()


def test_failed_open_releases_the_port_it_opened(tmp_path) -> None:
    from core.clock import SimClock
    from drivers.p2os.config import P2OSConfig
    from drivers.p2os.driver import P2OS
    from drivers.pty_pair import PtyPair

    with PtyPair() as pair:  # nobody on the device end: the handshake times out
        clock = SimClock()
        drv = P2OS(P2OSConfig(port=pair.slave_path, sync_tries=1, sync_timeout=0.05, baud_fallback=False), clock,
                   runner=lockstep(lambda: clock.advance(0.01)))
        with pytest.raises(DeviceTimeout):
            drv.open()
        from drivers.transport import open_port
        open_port(pair.slave_path, exclusive=True).close()  # would fail if the driver still held its lock
        with pytest.raises(PortError):
            P2OS(P2OSConfig(port=str(tmp_path / "ttyNOPE")), clock, runner=lockstep(lambda: clock.advance(0.01))).open()


def test_pulled_cable_with_reconnect_reopens_the_port_and_recovers() -> None:
    """A TCP robot (MobileSim's port) that goes away and comes back on the same address."""
    import socket
    import threading

    from core.clock import RealClock
    from drivers.p2os.config import P2OSConfig
    from drivers.p2os.driver import P2OS
    from fakes.p2os.serve import SteppingCore
    from fakes.runner import RealTimeServer

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        tcp = s.getsockname()[1]
    server = RealTimeServer(lambda: SteppingCore(FakeP2OSConfig()), tcp=tcp).start()
    cfg = P2OSConfig(port=server.address, reconnect=True, reconnect_backoff=0.1, reconnect_backoff_max=0.4,
                     sync_timeout=0.2, sync_tries=1)
    drv = P2OS(cfg, RealClock())
    wake = threading.Event()

    def wait_for(cond, limit: float) -> bool:
        deadline = time.monotonic() + limit
        while not cond():
            if time.monotonic() > deadline:
                return False
            drv.drive(0.1, 0.0)  # the loop keeps asking; while lost it must neither raise nor block
            wake.wait(0.02)
        return True

    try:
        drv.open()
        server.stop()  # the cable is pulled: the socket closes
        assert wait_for(lambda: drv.lost, 5.0)
        server = RealTimeServer(lambda: SteppingCore(FakeP2OSConfig()), tcp=tcp).start()
        assert wait_for(lambda: not drv.lost, 10.0)
        t = drv.state().timestamp
        assert wait_for(lambda: drv.state().timestamp > t, 2.0) and drv.state().motors_enabled
    finally:
        drv.close()
        server.stop()
