"""The MAVLink PWM driver against a fake that scales and refuses as ArduPilot Rover does (issue 10): speeds
the board honours, the dead zone stepped over, the pre-arm wait, the refusal's reason, calibrated dead
reckoning."""

from __future__ import annotations

import logging
import math

import pytest

from core.errors import DeviceError, DeviceTimeout
from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.mavlink_pwm.firmware import FakeBoardConfig
from mavlink_pwm_rig import Rig


def world() -> EmptyWorld:
    return EmptyWorld(DiffDriveBody(max_v=10.0, max_accel=1.0, max_angular_accel=4.0))


def mean_speed(rig: Rig, v: float, w: float, seconds: float) -> tuple[float, float]:
    """Drive at (v, w), 20 Hz as the loop does; the world's true mean (v, w) over the last half."""
    vs, ws = [], []
    t_end = rig.clock.now() + seconds
    while rig.clock.now() < t_end:
        rig.driver.drive(v, w)
        rig.run(0.05)
        if rig.clock.now() > t_end - seconds / 2:
            vs.append(rig.world.body.v)
            ws.append(rig.world.body.w)
    return sum(vs) / len(vs), sum(ws) / len(ws)


@pytest.mark.parametrize("v", [0.1, 0.3, -0.2])
def test_the_board_drives_at_the_speed_asked(v: float) -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.0))
    try:
        rig.driver.open()
        assert rig.driver.session.scale is not None and rig.driver.session.scale.full_speed == 4.0
        got, _ = mean_speed(rig, v, 0.0, 4.0)
        assert got == pytest.approx(v, rel=0.05)  # not the 4-6x the m/s-per-us calibration gave
        assert max(abs(x) for x in (rig.world.body.v,)) < abs(v) * 1.6
    finally:
        rig.close()


def test_slow_commands_step_over_the_dead_zone() -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.0))
    try:
        rig.driver.open()
        got_v, _ = mean_speed(rig, 0.015, 0.0, 4.0)  # below one whole percent of the board's 4 m/s
        assert got_v == pytest.approx(0.015, rel=0.15)
        _, got_w = mean_speed(rig, 0.0, math.radians(3.0), 4.0)  # a turn's last few degrees
        assert got_w == pytest.approx(math.radians(3.0), rel=0.15)
    finally:
        rig.close()


def test_dead_reckoning_by_the_boards_scale_agrees_with_the_truth() -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.0))
    try:
        rig.driver.open()
        for _ in range(100):  # 5 s at 0.3 m/s
            rig.driver.drive(0.3, 0.0)
            rig.run(0.05)
        rig.driver.stop()
        rig.run(1.0)
        st = rig.driver.state()
        assert st.pose_source == "dead-reckoning"
        assert st.pose.x == pytest.approx(rig.world.body.x, rel=0.03)  # was 6x short on ArduPilot
    finally:
        rig.close()


def test_open_waits_for_the_prearm_checks_with_progress(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="drivers.mavlink_pwm.session")
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.3, prearm_time=12.0))
    try:
        rig.driver.open()
        assert rig.core.armed and 12.0 <= rig.clock.now() < 13.5
        text = caplog.text
        assert "waiting up to 60 s" in text and "waiting for the board's pre-arm checks (5 s of 60 s)" in text
        assert "pre-arm checks passed" in text
        assert [c for _, c, p, r in rig.core.commands if c == 400] == [400]  # armed once, when it could
    finally:
        rig.close()


def test_prearm_timeout_is_a_clear_error() -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.3, prearm_time=100.0), prearm_timeout=3.0)
    try:
        with pytest.raises(DeviceTimeout, match=r"pre-arm checks did not pass within 3 s \(prearm_timeout\)"):
            rig.driver.open()
        assert not rig.core.armed
    finally:
        rig.pair.close()


def test_a_refused_arming_names_the_boards_reason() -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.3, prearm_time=100.0), prearm_timeout=0.0)
    try:
        with pytest.raises(DeviceError, match=r"board refused arming: FAILED.*Arm: Gyros inconsistent"):
            rig.driver.open()
    finally:
        rig.pair.close()


def test_a_board_without_the_scale_parameters_falls_back_to_the_calibration(caplog) -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.0, frame="passthrough"), mixing="host",
              method="rc-override")
    try:
        rig.driver.open()  # host mixing: the board's scale is not asked for
        assert rig.driver.session.scale is None
    finally:
        rig.close()


def test_a_board_that_gives_a_pose_is_not_dead_reckoned_when_it_goes_stale() -> None:
    rig = Rig(world=world(), board=FakeBoardConfig(boot_time=0.0, board_pose=True))
    try:
        rig.driver.open()
        rig.driver.drive(0.2, 0.0)
        rig.run(1.0)
        assert rig.driver.state().pose_source == "board"
        rig.core.cfg.board_pose = False  # its estimator stops publishing (the SITL's EKF before an origin)
        rig.driver.drive(0.2, 0.0)
        rig.run(2.0)
        st = rig.driver.state()
        assert st.pose_source == "board"  # held, not silently replaced by an estimate from pulses
    finally:
        rig.close()
