"""ArduPilot's own scale, read from the board's parameters (issue 10): dead zone, whole percents, speed scale."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.mavlink_pwm.board_scale import BoardMixer, BoardScale, RcScale, param_names
from drivers.mavlink_pwm.codec import MavCodec

SITL = {**{f"RC{c}_{k}": v for c in (1, 3) for k, v in (("MIN", 1000), ("TRIM", 1500), ("MAX", 2000), ("DZ", 30))},
        **{f"SERVO{c}_{k}": v for c in (1, 3) for k, v in (("MIN", 1000), ("TRIM", 1500), ("MAX", 2000))},
        "CRUISE_SPEED": 2.0, "CRUISE_THROTTLE": 50.0}


def scale(**over) -> BoardScale:
    return BoardScale.from_params({**SITL, **over}, throttle_ch=3, steering_ch=1, left_out=1, right_out=3)


def test_the_trace_figures_from_the_parameters() -> None:
    s = scale()
    assert s.full_speed == 4.0  # 2 m/s at 50 %
    assert s.throttle.value(1800) == 57 and s.steering.value(1700) == 1627  # as the SITL trace shows
    assert s.throttle.value(1530) == 0 and s.throttle.value(1534) == 0 and s.throttle.value(1535) == 1
    assert s.throttle.nearest_pulse(1) == 1535  # the first pulse that moves anything, beyond the dead zone
    assert s.throttle.nearest_pulse(-1) == 1465
    assert s.output_calibration(1).speed_per_us == pytest.approx(4.0 / 500)


def test_missing_or_nonsense_parameters_are_named() -> None:
    with pytest.raises(KeyError, match="RC3_DZ"):
        BoardScale.from_params({k: v for k, v in SITL.items() if k != "RC3_DZ"}, 3, 1, 1, 3)
    with pytest.raises(ValueError, match="CRUISE_SPEED"):
        scale(CRUISE_THROTTLE=0.0)
    with pytest.raises(ValueError, match="dead zone"):
        scale(RC3_DZ=600)
    assert param_names(3) == ("RC3_MIN", "RC3_TRIM", "RC3_MAX", "RC3_DZ")


def test_slow_speeds_step_over_the_dead_zone_and_come_out_right_on_average() -> None:
    s = scale()
    m = BoardMixer(s, wheel_base=0.3)
    got = [s.throttle.value(m.channels(0.1, 0.0)[0]) for _ in range(200)]
    assert set(got) == {2, 3}  # 0.1 m/s is 2.5 % of 4 m/s: the board has only whole percents
    assert sum(got) / len(got) * 4.0 / 100 == pytest.approx(0.1, rel=0.01)
    slow = [s.throttle.value(m.channels(0.015, 0.0)[0]) for _ in range(200)]  # below one percent
    assert max(slow) == 1 and sum(slow) / len(slow) * 0.04 == pytest.approx(0.015, rel=0.05)
    assert m.channels(0.0, 0.0) == (1500, 1500)


@settings(max_examples=200, deadline=None)
@given(st.floats(-3.9, 3.9), st.floats(-20.0, 20.0), st.integers(0, 60))
def test_mean_command_matches_what_is_asked(v: float, w: float, dz: int) -> None:
    s = scale(RC1_DZ=dz, RC3_DZ=dz)
    m = BoardMixer(s, wheel_base=0.3)
    want_t, want_s = m.wanted(v, w)
    t = [m.channels(v, w) for _ in range(100)]
    mean_t = sum(s.throttle.value(a) for a, _ in t) / len(t)
    mean_s = sum(s.steering.value(b) for _, b in t) / len(t)
    assert abs(mean_t - want_t) <= 0.05 + 2.0 / len(t)
    assert abs(mean_s - want_s) <= 0.05 * 100 + 20 / len(t) * 100 / 10
    assert all(s.throttle.min <= a <= s.throttle.max and s.steering.min <= b <= s.steering.max for a, b in t)


@given(st.integers(900, 2100), st.integers(0, 100))
def test_rc_value_is_monotonic_and_zero_inside_the_dead_zone(pwm: int, dz: int) -> None:
    rc = RcScale(1000, 1500, 2000, dz, 100)
    assert rc.value(pwm) <= rc.value(pwm + 1)
    if abs(pwm - 1500) <= dz:
        assert rc.value(pwm) == 0


def test_param_request_read_bytes_decode() -> None:
    from pymavlink.dialects.v20 import ardupilotmega as mavlink
    data = MavCodec(255, 190).param_request_read_bytes(1, 1, "RC3_DZ")
    (msg,) = mavlink.MAVLink(None).parse_buffer(data)
    assert msg.get_type() == "PARAM_REQUEST_READ" and msg.param_id == "RC3_DZ" and msg.param_index == -1
    with pytest.raises(ValueError):
        MavCodec().param_request_read_bytes(1, 1, "A" * 17)


def test_speeds_of_pulses_invert_the_mix() -> None:
    s = scale()
    assert s.speeds(1800, 1500, 0.3) == pytest.approx((2.28, 0.0))  # the trace's plateau
    v, w = s.speeds(1500, 1700, 0.3)  # steering right: clockwise
    assert v == pytest.approx(0.0) and w == pytest.approx(-2 * 0.3616 * 4.0 / 0.3, rel=1e-3)
    m = BoardMixer(s, 0.3)
    t, st_ = m.channels(0.5, 0.4)
    v, w = s.speeds(t, st_, 0.3)
    assert v == pytest.approx(0.5, abs=0.04) and w == pytest.approx(0.4, abs=0.06)


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.sampled_from([0, 30, 80]))
def test_no_single_command_puts_the_wheels_past_the_limits(fv: float, fw: float, dz: int) -> None:
    """Rounding to whole percents plus the carried remainder once gave 0.516 m/s for a 0.5 limit."""
    max_v, max_w, wb = 0.5, 2.0, 0.4
    mixer = BoardMixer(scale(RC3_DZ=dz, RC1_DZ=dz), wb, max_v=max_v, max_w=max_w)
    for _ in range(30):
        t, s = mixer.channels(fv * max_v, fw * max_w)
        v, w = mixer.scale.speeds(t, s, wb)
        assert abs(v) <= max_v * (1 + 1e-9) and abs(w) <= max_w * (1 + 1e-9), (t, s, v, w)


def test_at_the_corner_the_output_stays_close_under_the_limits() -> None:
    mixer = BoardMixer(scale(), 0.4, max_v=0.5, max_w=2.0)
    for _ in range(20):
        v, w = mixer.scale.speeds(*mixer.channels(0.5, -2.0), 0.4)
        assert 0.95 * 0.5 <= abs(v) <= 0.5 and 0.95 * 2.0 <= abs(w) <= 2.0


@pytest.mark.parametrize("want", [float("nan"), float("inf"), float("-inf")])
def test_a_non_finite_value_is_trim_not_full_output(want: float) -> None:
    s = scale()
    assert s.throttle.nearest_pulse(want) == s.throttle.trim
    assert s.steering.nearest_pulse(want) == s.steering.trim
