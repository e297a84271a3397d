"""The fake board scales and refuses as ArduPilot Rover does (issue 10): the RC dead zone around trim, the
throttle as a share of the vehicle's speed (not m/s), pre-arm checks reported in SYS_STATUS, the arming
refusal's reason sent after the FAILED acknowledgement, parameters by their current names."""

from __future__ import annotations

import pytest

from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.mavlink_pwm.firmware import PREARM_CHECK, FakeBoardConfig, make_fake
from fakes.mavlink_pwm.outputs import RcInput

from test_mavlink_pwm_firmware import Gcs, run_until


def armed_board(**kw):
    core = make_fake(EmptyWorld(DiffDriveBody(wheel_base=0.3, max_v=10.0, max_accel=50.0)),
                     FakeBoardConfig(boot_time=0.0, **kw))
    g = Gcs(core)
    g.step(0.0)
    g.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    run_until(g, 0.1)
    assert core.armed
    return core, g


def drive(g: Gcs, throttle: int, steering: int, until: float) -> None:
    t = g.now
    while t < until:
        g.mav.rc_channels_override_send(1, 1, steering, 65535, throttle, 65535, 65535, 65535, 65535, 65535)
        run_until(g, min(until, t + 0.1))
        t = g.now


@pytest.mark.parametrize("pwm, want", [(1500, 0), (1529, 0), (1530, 0), (1531, 0), (1535, 1), (1800, 57),
                                       (2000, 100), (2100, 100), (1470, 0), (1400, -14), (1000, -100)])
def test_rc_dead_zone_as_the_firmware_computes_it(pwm: int, want: int) -> None:
    assert RcInput(1000, 1500, 2000, 30).angle(pwm, 100) == want


def test_pulses_inside_the_dead_zone_move_nothing() -> None:
    core, g = armed_board()
    drive(g, 1525, 1520, 1.5)  # 25 us of throttle, 20 us of steering: inside the 30 us dead zone
    assert core.outputs[0] == core.outputs[2] == 1500
    assert core.world.body.cmd_v == 0.0 and core.world.body.cmd_w == 0.0
    drive(g, 1560, 1500, 3.0)  # beyond it: 100 * 30 / 470 = 6 %
    assert core.outputs[0] == core.outputs[2] == 1530
    assert core.world.body.cmd_v == pytest.approx(0.06 * 4.0, rel=0.01)


def test_throttle_is_a_share_of_the_vehicles_speed_not_m_per_s() -> None:
    """The recorded SITL rover: 1800 us -> 57 % -> 2.28 m/s (CRUISE_SPEED 2 m/s at CRUISE_THROTTLE 50 %)."""
    core, g = armed_board()
    drive(g, 1800, 1500, 3.0)
    assert core.outputs[0] == core.outputs[2] == 1785
    assert core.world.body.cmd_v == pytest.approx(2.28, abs=0.01)
    slow, gs = armed_board(cruise_speed=1.0, cruise_throttle=50.0)  # a slower vehicle, its own scale
    drive(gs, 1800, 1500, 3.0)
    assert slow.world.body.cmd_v == pytest.approx(1.14, abs=0.01)


def test_skid_mixing_shares_out_a_saturated_command() -> None:
    core, g = armed_board()
    drive(g, 2000, 2000, 2.0)  # full throttle and full right steering: 1 + 1 -> each halved
    assert core.outputs[0] == 2000 and core.outputs[2] == 1500


def test_arming_is_refused_until_the_prearm_checks_pass_with_the_reason_after_the_ack() -> None:
    core = make_fake(EmptyWorld(), FakeBoardConfig(boot_time=0.3, prearm_time=5.0))
    g = Gcs(core)
    g.mav.request_data_stream_send(1, 1, 2, 10, 1)  # EXTENDED_STATUS: SYS_STATUS
    run_until(g, 1.0, dt=0.001)
    health = [m.onboard_control_sensors_health & PREARM_CHECK for _, m in g.of("SYS_STATUS")]
    assert health and not any(health)
    assert all(m.onboard_control_sensors_present & PREARM_CHECK for _, m in g.of("SYS_STATUS"))
    g.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    run_until(g, 1.01, dt=0.0005)
    ((t_ack, ack),) = [(t, m) for t, m in g.of("COMMAND_ACK") if m.command == 400]
    assert ack.result == 4 and not core.armed  # MAV_RESULT_FAILED
    ((t_txt, txt),) = [(t, m) for t, m in g.of("STATUSTEXT") if m.text.startswith("Arm")]
    assert txt.text == "Arm: Gyros inconsistent" and txt.severity == 2
    assert 0.001 <= t_txt - t_ack <= 0.003  # after the acknowledgement, not with it
    run_until(g, 5.5, dt=0.01)
    assert g.of("SYS_STATUS", since=5.1)[-1][1].onboard_control_sensors_health & PREARM_CHECK
    g.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    run_until(g, 5.6)
    assert core.armed


def test_force_arm_skips_the_prearm_checks() -> None:
    core = make_fake(EmptyWorld(), FakeBoardConfig(boot_time=0.0, prearm_time=30.0))
    g = Gcs(core)
    g.step(0.0)
    g.mav.command_long_send(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0)
    run_until(g, 0.1)
    assert core.armed


def test_parameters_by_their_current_names() -> None:
    core = make_fake(EmptyWorld(), FakeBoardConfig(boot_time=0.0, sysid=7))
    g = Gcs(core)
    g.step(0.0)
    for name in ("MAV_SYSID", "RC3_DZ", "RC1_DZ", "RC3_TRIM", "RC3_MAX", "CRUISE_SPEED", "CRUISE_THROTTLE"):
        g.mav.param_request_read_send(7, 1, name.encode(), -1)
    run_until(g, 0.3)
    got = {m.param_id: m.param_value for _, m in g.of("PARAM_VALUE")}
    assert got == {"MAV_SYSID": 7.0, "RC3_DZ": 30.0, "RC1_DZ": 30.0, "RC3_TRIM": 1500.0, "RC3_MAX": 2000.0,
                   "CRUISE_SPEED": 2.0, "CRUISE_THROTTLE": 50.0}


def test_equal_and_opposite_wheel_commands_give_equal_and_opposite_pulses() -> None:
    from fakes.mavlink_pwm.outputs import ServoOutput
    out = ServoOutput()
    for f in (0.0213, 0.1, 0.3617, 0.999):
        assert out.pwm(f) - 1500 == 1500 - out.pwm(-f)  # a turn in place must not creep backward
