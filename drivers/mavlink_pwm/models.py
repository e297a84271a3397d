"""MAVLink and ArduPilot Rover constants the driver relies on, each with its source.

Sources are the keys of /work/shared/docs/protocols/mavlink-pwm.md section 15.
"""

from __future__ import annotations

import math

# MAV_TYPE / MAV_AUTOPILOT [mavlink minimal.xml]
MAV_TYPE_GROUND_ROVER = 10
MAV_TYPE_SURFACE_BOAT = 11
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4

# Types that are not vehicles: a driver must not lock onto their heartbeats
# [pymavlink mavutil.py probably_vehicle_heartbeat]: GCS, gimbal 26, ADS-B 27, onboard controller.
NON_VEHICLE_TYPES = frozenset({MAV_TYPE_GCS, 26, 27, MAV_TYPE_ONBOARD_CONTROLLER})

# MAV_MODE_FLAG bits [mavlink minimal.xml]: test only SAFETY_ARMED for "armed" (sheet section 3).
MODE_FLAG_SAFETY_ARMED = 128
MODE_FLAG_CUSTOM_MODE_ENABLED = 1

# ArduPilot Rover custom_mode numbers [mavlink ardupilotmega.xml ROVER_MODE].
ROVER_MODES = {0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE",
               8: "DOCK", 9: "CIRCLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED",
               16: "INITIALISING"}
ROVER_MODE_MANUAL = 0
ROVER_MODE_INITIALISING = 16

# MAV_CMD numbers [mavlink common.xml].
CMD_DO_SET_MODE = 176
CMD_DO_SET_SERVO = 183
CMD_COMPONENT_ARM_DISARM = 400
CMD_SET_MESSAGE_INTERVAL = 511
ARM_FORCE_MAGIC = 21196  # param2 of 400: skip arming checks [ArduPilot dev docs "Arming and Disarming"]

# MAV_RESULT [mavlink common.xml].
MAV_RESULTS = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
               5: "IN_PROGRESS", 6: "CANCELLED", 7: "COMMAND_LONG_ONLY", 8: "COMMAND_INT_ONLY",
               9: "COMMAND_UNSUPPORTED_MAV_FRAME", 10: "NOT_IN_CONTROL"}
RESULT_ACCEPTED = 0
RESULT_IN_PROGRESS = 5

# RC_CHANNELS_OVERRIDE special values [mavlink common.xml], [ArduPilot GCS_Common.cpp] (sheet 5.2):
# channels 1-8: 65535 = ignore (keep previous override), 0 = release to the receiver;
# channels 9-18: 0 or 65535 = ignore, 65534 = release. Stop is the neutral pulse, never 0.
RC_IGNORE_1_8 = 65535
RC_RELEASE_1_8 = 0
RC_IGNORE_9_18 = 0
RC_RELEASE_9_18 = 65534

# ArduPilot RC_OVERRIDE_TIME default: overrides expire 3.0 s after the last real value
# [ArduPilot libraries/RC_Channel/RC_Channels_VarInfo.h].
ARDUPILOT_OVERRIDE_TIMEOUT = 3.0

# Message ids the driver asks streams for [mavlink common.xml].
PILOT_INPUT_MODES = (0, 1, 3)  # Rover MANUAL, ACRO, STEERING: the motors follow pilot input (sheet 5.5)
MSG_SYS_STATUS = 1
SYS_STATUS_PREARM_CHECK = 0x10000000  # MAV_SYS_STATUS_PREARM_CHECK in onboard_control_sensors_* [common.xml]
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_SERVO_OUTPUT_RAW = 36
MSG_DISTANCE_SENSOR = 132
MSG_BATTERY_STATUS = 147

# MAV_SENSOR_ORIENTATION -> mounting angle in the robot frame (rad, CCW from forward, REP-103).
# MAVLink yaw is a clockwise body rotation, so ROTATION_YAW_90 (2) points RIGHT: ArduPilot's
# RNGFND1_ORIENT documents "0:Forward, 1:Forward-Right, 2:Right, 3:Back-Right, 4:Back,
# 5:Back-Left, 6:Left, 7:Forward-Left, 24:Up, 25:Down" [ArduPilot libraries/AP_RangeFinder/
# AP_RangeFinder_Params.cpp]. The fact sheet's "left 2 (YAW_90), right 6" is wrong on this point.
# A config `angle_deg` per sensor id overrides the table.
ORIENTATION_ANGLE = {0: 0.0, 1: -math.pi / 4, 2: -math.pi / 2, 3: -3 * math.pi / 4, 4: math.pi,
                     5: 3 * math.pi / 4, 6: math.pi / 2, 7: math.pi / 4, 12: math.pi}
ORIENTATION_BACKWARD = 12  # ROTATION_PITCH_180: pointing backward
ORIENTATION_UP = 24
ORIENTATION_DOWN = 25

# MAVLink signing timestamps count 10 us since 2015-01-01 00:00 UTC [mavlink.io "Message Signing"].
SIGNING_EPOCH_UNIX = 1420070400
