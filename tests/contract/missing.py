"""Contract tests that still fail for an implementation because a named piece of issue 9 has not landed.

Each becomes `xfail(strict=True)` (conftest.py): the day the piece lands the test passes, the strict
xfail turns that into a failure, and its line here must go. Never a weaker assertion instead.
"""

from __future__ import annotations

STATE_AFTER_CLOSE = ("DriveBase.state() (drivers/interfaces.py template, driver-core) does not check "
                     "closed: state() after close() returns the last state instead of raising DeviceClosed")
P2OS_SESSION = ("the P2OS driver is not yet on a drivers.runner runner (driver-core: P2OS session); its "
                "lockstep poll() lets a reader failure escape instead of recording it as DeviceFailed")
VISCA_AFTER_CLOSE = "ViscaPanTilt.position() after close() does not raise DeviceClosed (no PanTilt template for it)"

# (contract file, test function, implementation) -> what is missing
MISSING: dict[tuple[str, str, str], str] = {
    ("drivebase", "test_use_after_close_raises_device_closed", "p2os"): STATE_AFTER_CLOSE,
    ("drivebase", "test_use_after_close_raises_device_closed", "kobuki"): STATE_AFTER_CLOSE,
    ("drivebase", "test_use_after_close_raises_device_closed", "mavlink-pwm"): STATE_AFTER_CLOSE,
    ("drivebase", "test_a_reader_failure_surfaces_from_the_next_call_naming_the_device", "p2os"): P2OS_SESSION,
    ("drivebase", "test_after_a_reader_failure_the_loops_stop_still_reaches_the_wheels", "p2os"): P2OS_SESSION,
    ("drivebase", "test_a_reader_failure_stops_the_wheels_within_one_tick_of_the_next_call", "p2os"): P2OS_SESSION,
    ("properties", "test_random_sequences_with_reader_failures_stop_the_wheels_within_one_tick", "p2os"): P2OS_SESSION,
    ("pantilt", "test_use_after_close_raises_device_closed", "visca"): VISCA_AFTER_CLOSE,
}
