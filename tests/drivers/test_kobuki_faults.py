"""Faults (issue 3 point 6) for the Kobuki: each gives a clear error or a logged resync, stops, never hangs."""

from __future__ import annotations

import logging
import random

import pytest

from core.clock import SimClock
from core.errors import DeviceFailed, DeviceTimeout, PortError, ProtocolError
from drivers.kobuki.config import KobukiConfig
from drivers.kobuki.driver import Kobuki
from drivers.pty_pair import PtyPair
from drivers.runner import lockstep
from fakes.kobuki.firmware import KobukiFakeOptions
from kobuki_rig import Rig


def base_controls(fake):
    return [r for r in fake.received if r.name == "base_control"]


class Mangle:
    """Wraps the fake's output: garbage between packets, or packets cut short, from time t_on."""

    def __init__(self, core, mode, t_on, seed=1):
        self.core, self.mode, self.t_on = core, mode, t_on
        self.rng = random.Random(seed)

    def feed(self, data, now):
        self.core.feed(data, now)

    def poll(self, now):
        out = self.core.poll(now)
        if now < self.t_on:
            return out
        mangled = []
        for pkt in out:
            if self.mode == "garbage":
                mangled += [bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 60))), pkt]
            elif self.mode == "truncate" and self.rng.random() < 0.5:
                mangled.append(pkt[:self.rng.randrange(3, len(pkt))])
            else:
                mangled.append(pkt)
        return mangled


def test_pty_closed_mid_run_raises_device_failed_from_every_call():
    with Rig() as rig:
        rig.driver.drive(0.3, 0.0)
        rig.run(0.2)
        rig.link.hang_up()
        rig.run(0.1)  # the runner records the dead port; the next call reports it
        with pytest.raises(DeviceFailed, match="kobuki.*cable") as info:
            rig.driver.state()
        assert isinstance(info.value.cause, PortError)
        with pytest.raises(DeviceFailed, match="kobuki"):
            rig.driver.drive(0.1, 0.0)
        assert not rig.driver.alive
        rig.driver.close()  # never raises for a dead device


def _silent_driver(pair, feed=None, **cfg):
    clock = SimClock()
    port = pair.open_driver_port(115200, timeout=0)

    def pump():
        clock.advance(0.01)
        if feed:
            pair.write(feed())
        pair.settle()

    return Kobuki(KobukiConfig(port=pair.slave_path, open_timeout=0.5, **cfg), clock, port=port, runner=lockstep(pump)), clock


def test_device_that_never_streams_times_out_with_a_clear_message():
    with PtyPair() as pair:
        drv, clock = _silent_driver(pair)
        with pytest.raises(DeviceTimeout, match="no feedback within 0.5 s.*switched on"):
            drv.open()
        assert 0.5 <= clock.now() < 0.6
        assert pair.read() == b""  # like kobuki_core: nothing sent before the first valid packet


def test_baud_mismatch_garbage_is_named():
    rng = random.Random(3)
    with PtyPair() as pair:
        drv, _ = _silent_driver(pair, feed=lambda: bytes(rng.randrange(256) for _ in range(20)).replace(b"\xaa", b"\x00"))
        with pytest.raises(DeviceTimeout, match="wrong baud rate"):
            drv.open()


@pytest.mark.parametrize("mode", ["garbage", "truncate"])
def test_random_bytes_and_truncated_packets_are_skipped_with_a_logged_resync(mode, caplog):
    rig = Rig()
    rig.link.core = Mangle(rig.fake, mode, t_on=0.3)
    caplog.set_level(logging.INFO, logger="drivers.kobuki")
    with rig:
        rig.run(2.0, lambda now: rig.driver.drive(0.3, 0.0))
        st = rig.driver.state()
        assert st.timestamp > rig.clock.now() - 0.1  # still current
        assert st.pose.x == pytest.approx(rig.world.body.x, abs=0.005)  # no packet mis-read
        assert rig.driver.alive
    assert any("resync" in r.message for r in caplog.records)


def test_frozen_stream_stops_the_motors_and_recovers(caplog):
    caplog.set_level(logging.INFO, logger="drivers.kobuki")
    with Rig(options=KobukiFakeOptions(watchdog=None), feedback_timeout=0.2) as rig:
        rig.run(0.5, lambda now: rig.driver.drive(0.3, 0.0))
        assert rig.world.body.v == pytest.approx(0.3, abs=0.01)
        rig.fake.streaming = False
        t_freeze = rig.clock.now()
        rig.run(0.8, lambda now: rig.driver.drive(0.3, 0.0) and False)
        assert not rig.driver.alive
        assert rig.driver.state().timestamp <= t_freeze + 0.02  # timestamps stopped advancing
        assert any("no valid feedback" in r.message for r in caplog.records)
        # from the moment the link was declared lost only stops go out, though drive() kept asking
        lost = [r.fields for r in base_controls(rig.fake) if r.t > t_freeze + 0.2 + 0.011]
        assert lost and all(f == {"speed": 0, "radius": 0} for f in lost)
        assert rig.world.body.v == pytest.approx(0.0, abs=1e-6)
        rig.fake.streaming = True
        rig.run(0.3, lambda now: rig.driver.drive(0.3, 0.0))
        assert rig.driver.alive
        assert rig.driver.state().timestamp > rig.clock.now() - 0.05
        assert base_controls(rig.fake)[-1].fields == {"speed": 300, "radius": 0}
        asks = [r.t for r in rig.fake.received if r.name == "request_extra"]
        assert asks[-1] > t_freeze + 0.8  # identity asked again once the stream came back
        # the loop reports a silent base once (SafetyStop); the session's side of it is INFO, loss and return
        said = [r for r in caplog.records if "feedback" in r.getMessage()]
        assert len(said) == 2 and all(r.levelno == logging.INFO for r in said)


def test_firmware_with_another_major_version_is_refused():
    rig = Rig(options=KobukiFakeOptions(firmware_version=(2, 0, 0)))
    with pytest.raises(ProtocolError, match="firmware 2.0.0"):
        rig.driver.open()
    rig.pair.close()
