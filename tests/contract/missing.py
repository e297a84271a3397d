"""Contract tests that still fail for an implementation because a named piece of issue 9 has not landed.

Each becomes `xfail(strict=True)` (conftest.py): the day the piece lands the test passes, the strict
xfail turns that into a failure, and its line here must go. Never a weaker assertion instead.
"""

from __future__ import annotations

STATE_AFTER_CLOSE = ("DriveBase.state() (drivers/interfaces.py template, driver-core) does not check "
                     "closed: state() after close() returns the last state instead of raising DeviceClosed")
P2OS_NO_STOP_AFTER_FAILURE = (
    "driver-core's P2OS session: after its runner records a reader failure, neither the driver nor an "
    "explicit stop() puts a stop on the wire; the wheels run on until the firmware watchdog (2 s)")
VISCA_AFTER_CLOSE = "ViscaPanTilt.position() after close() does not raise DeviceClosed (no PanTilt template for it)"

MAVLINK_DITHER_OVER_LIMIT = (
    "the MAVLink PWM driver on main's board-scale output (issue 10) sends pulses that put the fake's wheels "
    "past the limits at the corner (max_v, -max_w): 0.516 m/s and 2.05 rad/s for 0.5 and 2.0, beyond the "
    "test's 2 % allowance; the whole-percent output steps look like the cause (not yet traced)")

STOPS = "test_a_reader_failure_stops_the_wheels_within_one_tick_of_the_next_call"
LOOP_STOP = "test_after_a_reader_failure_the_loops_stop_still_reaches_the_wheels"
SEQUENCES = "test_random_sequences_with_reader_failures_stop_the_wheels_within_one_tick"
AFTER_CLOSE = "test_use_after_close_raises_device_closed"

# (contract file, test function, implementation) -> what is missing
MISSING: dict[tuple[str, str, str], str] = {
    **{("drivebase", AFTER_CLOSE, impl): STATE_AFTER_CLOSE for impl in ("p2os", "kobuki", "mavlink-pwm")},
    ("pantilt", AFTER_CLOSE, "visca"): VISCA_AFTER_CLOSE,
    **{("drivebase", f"test_commands_beyond_the_limits_are_clipped_to_them[mavlink-pwm-{cmd}]", "mavlink-pwm"):
       MAVLINK_DITHER_OVER_LIMIT for cmd in ("v-w", "float-max")},
    **{(where, test, "p2os"): P2OS_NO_STOP_AFTER_FAILURE
       for where, test in (("drivebase", STOPS), ("drivebase", LOOP_STOP), ("properties", SEQUENCES))},
}
