"""Contract tests that still fail for an implementation because a named piece of issue 9 has not landed.

Each becomes `xfail(strict=True)` (conftest.py): the day the piece lands the test passes, the strict
xfail turns that into a failure, and its line here must go. Never a weaker assertion instead.
"""

from __future__ import annotations

MAVLINK_DITHER_OVER_LIMIT = (
    "the MAVLink PWM driver on main's board-scale output (issue 10) sends pulses that put the fake's wheels "
    "past the limits at the corner (max_v, -max_w): 0.516 m/s and 2.05 rad/s for 0.5 and 2.0, beyond the "
    "test's 2 % allowance; the whole-percent output steps look like the cause (not yet traced)")


# (contract file, test function, implementation) -> what is missing
MISSING: dict[tuple[str, str, str], str] = {
    **{("drivebase", f"test_commands_beyond_the_limits_are_clipped_to_them[mavlink-pwm-{cmd}]", "mavlink-pwm"):
       MAVLINK_DITHER_OVER_LIMIT for cmd in ("v-w", "float-max")},
}
