"""The MAVLink PWM driver against the fake board over a real pseudo-terminal, in lockstep."""

from __future__ import annotations

import math
import os
import sys

import pytest

from core.errors import ConfigError, DeviceError, DeviceFailed, DeviceTimeout, PortError
from drivers.mavlink_pwm.config import ChannelCalibration, MavlinkPwmConfig, RangeMount
from core.schema import load
from fakes.kinematics import EmptyWorld
from fakes.mavlink_pwm.firmware import FakeBoardConfig, FakeSensor

sys.path.insert(0, os.path.dirname(__file__))
from mavlink_pwm_rig import Rig  # noqa: E402


class WallWorld(EmptyWorld):
    """An open floor with a wall across it at x = `wall` (m)."""

    def __init__(self, wall: float) -> None:
        super().__init__()
        self.wall = wall

    def raycast(self, x, y, angle, max_range):
        c = math.cos(angle)
        if c <= 1e-9:
            return None
        d = (self.wall - x) / c
        return d if 0 <= d <= max_range else None


@pytest.fixture
def rigs():
    made = []

    def make(*args, **kw):
        r = Rig(*args, **kw)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()


def overrides(core, since=0.0):
    return [(t, f) for t, kind, f in core.received if kind == "RC_CHANNELS_OVERRIDE" and t >= since]


def test_open_sets_manual_arms_and_asks_for_streams(rigs):
    r = rigs(board=FakeBoardConfig(initial_mode=4))  # board boots in HOLD
    r.driver.open()
    cmds = [c for _, c, _, _ in r.core.commands]
    assert cmds.count(511) >= 5 and cmds.index(176) < cmds.index(400)
    assert all(res == 0 for *_, res in r.core.commands)
    st = r.driver.state()
    assert st.extra["armed"] and st.extra["mode_name"] == "MANUAL" and st.motors_enabled
    r.run(3.0)
    hbs = [t for t, kind, f in r.core.received if kind == "HEARTBEAT"]
    gaps = [b - a for a, b in zip(hbs, hbs[1:])]
    assert gaps and max(gaps) <= 1.0 + 2 * r.dt  # our heartbeat at 1 Hz
    assert r.driver.info.details["system"] == 1 and r.driver.limits.max_v == r.config.max_v


def test_board_mixing_drives_the_world_with_the_right_signs(rigs):
    r = rigs()
    r.driver.open()
    r.driver.drive(0.3, 0.0)
    r.run(2.0)
    body = r.world.body
    assert body.x > 0.3 and abs(body.y) < 1e-6
    st = r.driver.state()
    assert st.v == pytest.approx(body.v, rel=0.05)
    assert r.core.outputs[0] == r.core.outputs[2] > 1500
    r.driver.drive(0.0, 1.0)  # CCW
    r.run(2.0)
    assert body.w > 0.5 and r.core.outputs[2] > 1500 > r.core.outputs[0]
    assert r.driver.state().w == pytest.approx(body.w, rel=0.1)


def test_overrides_refresh_well_inside_the_board_timeout(rigs):
    r = rigs()
    r.driver.open()
    t0 = r.clock.now()
    r.driver.drive(0.2, 0.0)
    r.run(4.0)
    times = [t for t, _ in overrides(r.core, t0)]
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert max(gaps) <= r.config.refresh_period + 2 * r.dt
    assert r.core.ignored_overrides == 0  # sent as the GCS id the board trusts
    assert all(f["chan3_raw"] != 0 and f["chan2_raw"] == 65535 for _, f in overrides(r.core, t0))


def test_host_mixing_through_rc_passthrough_reaches_the_commanded_wheel_speeds(rigs):
    r = rigs(MavlinkPwmConfig(port="(pty)", mixing="host"), FakeBoardConfig(frame="passthrough"))
    r.driver.open()
    r.driver.drive(0.2, 0.5)
    r.run(2.0)
    assert r.world.body.v == pytest.approx(0.2, abs=0.01)
    assert r.world.body.w == pytest.approx(0.5, abs=0.02)


def test_servo_method_sets_plain_outputs(rigs):
    cfg = MavlinkPwmConfig(port="(pty)", mixing="host", method="servo")
    r = rigs(cfg, FakeBoardConfig(frame="servo"))
    r.driver.open()
    r.driver.drive(0.25, 0.0)
    r.run(1.0)
    assert r.core.outputs[0] == r.core.outputs[2] == 1700
    assert [res for _, c, _, res in r.core.commands if c == 183][-1] == 0
    assert r.world.body.v == pytest.approx(0.25, abs=0.01)


def test_servo_method_on_skid_outputs_is_a_clear_error(rigs):
    r = rigs(MavlinkPwmConfig(port="(pty)", mixing="host", method="servo"), FakeBoardConfig(frame="skid"))
    with pytest.raises(DeviceError, match="refused DO_SET_SERVO on output 1: FAILED.*SERVOn_FUNCTION is 0"):
        r.driver.open()  # checked at open, before anything can move
    assert r.world.body.v == 0.0


def test_lost_heartbeat_neutral_within_timeout_then_recovers(rigs):
    r = rigs(heartbeat_timeout=1.5)
    r.driver.open()
    r.driver.drive(0.3, 0.0)
    r.run(1.0)
    last_heard = r.driver.state().timestamp
    r.silent = True  # the board keeps running but nothing reaches the driver
    r.run(3.0)
    st = r.driver.state()
    assert st.extra["lost"] and st.timestamp == last_heard  # timestamps stop advancing
    neutral_at = next(t for t, f in overrides(r.core, last_heard) if f["chan3_raw"] == 1500)
    assert neutral_at - last_heard <= 1.5 + 2 * r.dt + 0.2
    r.driver.drive(0.3, 0.0)  # held at neutral while the board is gone
    r.run(0.3)
    assert all(f["chan3_raw"] == 1500 for _, f in overrides(r.core, neutral_at))
    r.silent = False
    r.run(1.5)
    assert not r.driver.state().extra["lost"]
    r.driver.drive(0.3, 0.0)
    r.run(0.5)
    assert overrides(r.core)[-1][1]["chan3_raw"] > 1500


def test_garbled_frames_are_skipped_and_counted(rigs):
    r = rigs()
    r.driver.open()
    r.driver.drive(0.2, 0.0)
    junk = bytes([0xFD, 0x20, 0x00, 0x00, 0x01, 0x01, 0x01, 0x24, 0x00, 0x00]) + bytes(range(40)) + b"\xfe\x05"
    for _ in range(20):
        r.pair.write(junk)
        r.run(0.1)
    st = r.driver.state()
    assert st.extra["bad_frames"] + st.extra["garbage_bytes"] > 0
    assert st.timestamp == pytest.approx(r.clock.now(), abs=0.15) and st.extra["armed"]
    assert r.world.body.v > 0.1


def test_wrong_system_id_is_a_clear_error(rigs):
    r = rigs(board=FakeBoardConfig(sysid=2), connect_timeout=2.0)
    with pytest.raises(DeviceTimeout, match=r"heard only system 2 component 1.*target_system"):
        r.driver.open()


def test_target_system_zero_locks_onto_the_first_vehicle(rigs):
    r = rigs(board=FakeBoardConfig(sysid=7), target_system=0)
    r.driver.open()
    assert r.driver.info.details["system"] == 7 and r.driver.state().extra["armed"]


def test_signed_link_drives(rigs, monkeypatch):
    monkeypatch.setenv("TEST_MAV_KEY", "bench passphrase")
    from fakes.mavlink_pwm.board_config import secret_to_key
    r = rigs(board=FakeBoardConfig(signing_key=secret_to_key("bench passphrase")), signing_key_env="TEST_MAV_KEY")
    r.driver.open()
    r.driver.drive(0.2, 0.0)
    r.run(1.0)
    assert r.world.body.v > 0.1 and r.core.rejected == 0 and r.driver.info.details["signed"]


def test_signed_driver_rejects_an_unsigned_board(rigs, monkeypatch):
    monkeypatch.setenv("TEST_MAV_KEY", "bench passphrase")
    r = rigs(signing_key_env="TEST_MAV_KEY", connect_timeout=1.5)
    with pytest.raises(DeviceTimeout, match="signature"):
        r.driver.open()


def test_signed_board_ignores_an_unsigned_driver(rigs):
    from fakes.mavlink_pwm.board_config import secret_to_key
    r = rigs(board=FakeBoardConfig(signing_key=secret_to_key("k")), command_timeout=0.5)
    with pytest.raises(DeviceTimeout, match="COMMAND_ACK"):
        r.driver.open()
    assert r.core.rejected > 0 and not r.core.commands and not r.core.armed


def test_drive_before_open_is_refused_and_stop_is_safe(rigs):
    r = rigs()
    r.driver.stop()
    with pytest.raises(DeviceError, match="before open"):
        r.driver.drive(0.1, 0.0)


def test_missing_signing_secret_is_named(rigs):
    r = rigs(signing_key_env="NO_SUCH_MAV_KEY_VAR")
    with pytest.raises(DeviceError, match="NO_SUCH_MAV_KEY_VAR"):
        r.driver.open()


def test_close_sends_neutral_then_disarms(rigs):
    r = rigs()
    r.driver.open()
    r.driver.drive(0.3, 0.0)
    r.run(1.0)
    r.driver.close()
    for _ in range(5):
        r.clock.advance(r.dt)
        r.link.poll(r.clock.now())
    assert not r.core.armed
    assert overrides(r.core)[-1][1]["chan3_raw"] == 1500
    with pytest.raises(DeviceError):
        r.driver.drive(0.1, 0.0)


def test_pulled_cable_is_reported_from_state_and_drive(rigs):
    r = rigs()
    r.driver.open()
    r.link.hang_up()
    with pytest.raises(DeviceFailed, match="mavlink-pwm.*cable") as info:
        for _ in range(50):
            r.clock.advance(r.dt)
            r.driver.poll(r.clock.now())  # the runner records the dead port; state() reports it
            r.driver.state()
    assert isinstance(info.value.cause, PortError)
    with pytest.raises(DeviceFailed):
        r.driver.drive(0.1, 0.0)
    r.driver.close()  # never raises for a dead device


def test_ranges_battery_and_dead_reckoning(rigs):
    world = WallWorld(1.5)
    board = FakeBoardConfig(sensors=[FakeSensor(id=0, orientation=0, x=0.15), FakeSensor(id=1, orientation=6)])
    cfg = MavlinkPwmConfig(port="(pty)", ranges=[RangeMount(id=0, x=0.15)])
    r = rigs(cfg, board, world=world)
    r.driver.open()
    r.run(0.5)
    st = r.driver.state()
    front, left = st.ranges
    assert front.distance == pytest.approx(1.35, abs=0.01) and front.angle == 0.0 and front.x == 0.15
    assert left.angle == pytest.approx(math.pi / 2) and left.distance is None and left.max_range == 4.0
    assert st.battery_voltage == pytest.approx(12.6, abs=0.05) and st.battery_fraction == pytest.approx(1.0)
    r.driver.drive(0.3, 0.0)
    r.run(2.0)
    st = r.driver.state()
    assert st.pose_source == "dead-reckoning"
    assert st.pose.x == pytest.approx(r.world.body.x, rel=0.1)
    assert st.ranges[0].distance < 1.35 - 0.3


def test_board_pose_when_the_board_sends_one(rigs):
    r = rigs(board=FakeBoardConfig(board_pose=True))
    r.driver.open()
    r.driver.drive(0.2, 0.4)
    r.run(2.0)
    st, body = r.driver.state(), r.world.body
    assert st.pose_source == "board"
    assert (st.pose.x, st.pose.y, st.pose.theta) == pytest.approx((body.x, body.y, body.theta), abs=0.03)


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match=r"left: min_us"):
        load(MavlinkPwmConfig, {"type": "mavlink-pwm", "left": {"min_us": 1600}}, "robot.yaml")
    with pytest.raises(ConfigError, match="needs mixing: host"):
        load(MavlinkPwmConfig, {"type": "mavlink-pwm", "method": "servo"})
    with pytest.raises(ConfigError, match="refresh_period"):
        load(MavlinkPwmConfig, {"type": "mavlink-pwm", "refresh_period": 1.5})
    with pytest.raises(ConfigError, match="did you mean `baud`"):
        load(MavlinkPwmConfig, {"type": "mavlink-pwm", "baudd": 57600})
    cfg = load(MavlinkPwmConfig, {"type": "mavlink-pwm", "port": "udpout:127.0.0.1:14550",
                                  "left": {"channel": 1, "deadband_us": 30, "inverted": True}})
    assert cfg.is_connection_string and cfg.left == ChannelCalibration(channel=1, deadband_us=30, inverted=True)


def test_fake_set_up_from_the_device_config(rigs, monkeypatch):
    monkeypatch.setenv("TEST_MAV_KEY", "shared")
    cfg = MavlinkPwmConfig(port="(pty)", mixing="host", method="servo", mode=None, target_system=3,
                           left=ChannelCalibration(channel=1, deadband_us=30),
                           right=ChannelCalibration(channel=3, deadband_us=30, inverted=True),
                           ranges=[RangeMount(id=4, angle_deg=90.0, y=0.1)], signing_key_env="TEST_MAV_KEY")
    r = rigs(cfg, board=cfg, world=WallWorld(50.0))  # make_fake(world, device_config)
    assert r.core.cfg.sysid == 3 and r.core.cfg.frame == "servo" and r.core.cfg.sensors[0].orientation == 6
    r.driver.open()
    r.driver.drive(0.2, 0.0)
    r.run(1.5)
    assert r.core.outputs[0] == 1690 and r.core.outputs[2] == 1310  # inverted right side, past the deadband
    assert r.world.body.v == pytest.approx(0.2, abs=0.01) and abs(r.world.body.w) < 1e-6
    assert r.driver.state().ranges[0].angle == pytest.approx(math.pi / 2)
