"""Kobuki model parameters, each with its source (fact sheet §6 cites them).

KDOC = kobuki-base/kobuki_documentation doc/conversions.rst and
specifications.rst; KC-DD = kobuki_core src/driver/diff_drive.cpp;
KC-BAT = kobuki_core src/driver/battery.cpp; KC-MISC = acceleration_limiter.hpp.
"""

from __future__ import annotations

import math

from core.types import DriveLimits

BAUD = 115200  # KDOC specifications.rst: 115200 8N1, no autobaud
FEEDBACK_PERIOD = 0.020  # s, KDOC protocol.rst: feedback "streamed back ... at a rate of 20ms"

WHEEL_BASE = 0.230  # m, wheel centre to centre (KDOC conversions.rst; KC-DD bias 0.23)
WHEEL_RADIUS = 0.035  # m (KDOC conversions.rst; KC-DD)
METRES_PER_TICK = 0.000085292090497737556558  # KDOC conversions.rst
TICKS_PER_METRE = 1.0 / METRES_PER_TICK  # 11724.41658 ticks/m (KDOC)
ENCODER_MODULO = 65536  # u16 encoders wrap 65535 -> 0 (KDOC protocol.rst)

MAX_SPEED = 0.70  # m/s, KDOC specifications.rst "Maximum translational velocity: 70 cm/s"
MAX_TURN_RATE = math.radians(180.0)  # rad/s, KDOC specifications.rst (gyro degrades above 110 deg/s)

# kobuki_core's acceleration limiter defaults (KC-MISC acceleration_limiter.hpp, sheet §4.1).
ACCEL = 0.5  # m/s^2
ANGULAR_ACCEL = 3.5  # rad/s^2

# Battery thresholds, kobuki_core defaults (KC-BAT; KROS base.yaml).
BATTERY_CAPACITY = 16.5  # V, counts as 100 %
BATTERY_LOW = 14.0  # V
BATTERY_DANGEROUS = 13.2  # V, counts as 0 %

FIRMWARE_MAJOR = 1  # kobuki_core refuses any other major version (KC-PKT firmware.cpp)
RECOMMENDED_FIRMWARE = ("1.1.4", "1.2.0")  # kobuki_core warns for others (KC-PKT firmware.cpp)

GP_OUTPUT_DEFAULT = 0x00F0  # all four external power rails on, LEDs off (KC-DRV shadow register init)

LIMITS = DriveLimits(max_v=MAX_SPEED, max_w=MAX_TURN_RATE, max_accel=ACCEL,
                     max_angular_accel=ANGULAR_ACCEL, wheel_base=WHEEL_BASE)


def battery_fraction(voltage: float, charged: bool = False, capacity: float = BATTERY_CAPACITY) -> float:
    """State of charge 0..1 by kobuki_core's linear rule (KC-BAT).

    percent = 95 * (V - 13.2) / (capacity - 13.2) + 5, clamped to 0..100;
    when the charger says "charged" the present voltage is the capacity.
    """
    if charged:
        capacity = max(voltage, BATTERY_DANGEROUS + 0.1)
    percent = 95.0 * (voltage - BATTERY_DANGEROUS) / (capacity - BATTERY_DANGEROUS) + 5.0
    return max(0.0, min(100.0, percent)) / 100.0
