"""A fake ArduPilot Rover (skid steer) or small MAVLink PWM board: sans-I/O firmware core.

Built on pymavlink's generated encoder/parser (a third-party codec, never the
driver's), from the fact sheet /work/shared/docs/protocols/mavlink-pwm.md and
the recorded SITL session in /work/shared/data/traces/mavlink/. It speaks
MAVLink 2 as system 1 component 1: heartbeat at 1 Hz (type GROUND_ROVER,
autopilot ARDUPILOTMEGA; base_mode 65 disarmed / 193 armed in MANUAL as in
the trace), arming (400), mode (176 and SET_MODE), DO_SET_SERVO (183),
stream requests (REQUEST_DATA_STREAM, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE),
a few PARAM_VALUEs, COMMAND_ACK for every COMMAND_LONG and COMMAND_INT (UNSUPPORTED for the
rest), RC overrides from the GCS id only with their 3 s timeout, outputs
mixed as `fakes.mavlink_pwm.outputs` says, wheels moved in the world, and
DISTANCE_SENSOR from world raycasts. With a signing key it signs everything
and drops unsigned or badly signed frames, as a signed ArduPilot link does.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Literal

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakes.kinematics import WorldView
from fakes.mavlink_pwm.outputs import (CRUISE_SPEED, CRUISE_THROTTLE, OUT_MAX, OUT_MIN, RC_DEAD_ZONE,
                                       RECEIVER_DEFAULT, STEERING_HIGH, THROTTLE_HIGH, THROTTLE_SLEW, TRIM, MotorModel,
                                       OverrideTable, RcInput, ServoOutput, SkidMixer)

log = logging.getLogger(__name__)

MODES = {0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE", 8: "DOCK",
         9: "CIRCLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED"}  # [mavlink ardupilotmega.xml]
INITIALISING = 16
PILOT_MODES = (0, 1, 3)  # modes that pass pilot input to the motors [sheet 5.5]
ACCEPTED, TEMP_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4  # MAV_RESULT [common.xml]

# Legacy stream groups -> the messages of each this fake can produce, after ArduPilot's
# STREAM_*_msgs tables [ArduPilot GCS_Mavlink.cpp, as indexed; sheet section 8].
STREAM_GROUPS = {
    2: ("SYS_STATUS", "POWER_STATUS"),       # EXTENDED_STATUS
    3: ("SERVO_OUTPUT_RAW", "RC_CHANNELS"),  # RC_CHANNELS
    6: ("LOCAL_POSITION_NED",),              # POSITION
    10: ("ATTITUDE",),                       # EXTRA1
    11: ("VFR_HUD",),                        # EXTRA2
    12: ("BATTERY_STATUS", "DISTANCE_SENSOR"),  # EXTRA3
}
MSG_IDS = {"SYS_STATUS": 1, "POWER_STATUS": 125, "SERVO_OUTPUT_RAW": 36, "RC_CHANNELS": 65,
           "LOCAL_POSITION_NED": 32, "ATTITUDE": 30, "VFR_HUD": 74, "BATTERY_STATUS": 147,
           "DISTANCE_SENSOR": 132, "HEARTBEAT": 0}
UNSIGNED_OK = (109, 166)  # RADIO_STATUS, RADIO: what ArduPilot still takes unsigned on a signed link
# SYS_STATUS onboard_control_sensors_* bit MAV_SYS_STATUS_PREARM_CHECK [mavlink common.xml]: the trace's
# board sets it present and enabled throughout and healthy only once its arming checks pass.
PREARM_CHECK = 0x10000000
ARM_FORCE = 21196  # param2 of COMPONENT_ARM_DISARM that skips the arming checks [mavlink common.xml]


@dataclass
class FakeSensor:
    """An ultrasonic ranger on the fake body."""

    id: int = 0
    orientation: int = 0  # MAV_SENSOR_ORIENTATION: 0 forward, 2 right, 4 back, 6 left (ArduPilot RNGFND_ORIENT)
    x: float = 0.15
    y: float = 0.0
    min_cm: int = 20
    max_cm: int = 400


# Mounting angle (rad, CCW) of the yaw-only orientations: MAVLink yaw is clockwise.
_ORIENT_ANGLE = {k: -k * math.pi / 4 for k in range(8)}


@dataclass
class FakeBoardConfig:
    """How the fake board is set up (its 'parameters')."""

    sysid: int = 1                 # MAV_SYSID (SYSID_THISMAV in older firmware)
    compid: int = 1
    gcs_sysid: int = 255           # MAV_GCS_SYSID (SYSID_MYGCS in older firmware)
    frame: Literal["skid", "passthrough", "servo"] = "skid"  # outputs 1/3: 73/74, RCIN1/RCIN3, or function 0
    override_timeout: float = 3.0  # RC_OVERRIDE_TIME
    boot_time: float = 0.35        # s of INITIALISING heartbeats (trace: 0.86 -> 1.21 s)
    initial_mode: int = 0          # INITIAL_MODE: MANUAL
    default_stream_hz: float = 0.0  # streams before anyone asks (the trace starts silent)
    board_pose: bool = False       # send LOCAL_POSITION_NED (the SITL only did once its EKF had an origin)
    left: MotorModel = field(default_factory=MotorModel)
    right: MotorModel = field(default_factory=MotorModel)
    sensors: list[FakeSensor] = field(default_factory=list)
    gcs_failsafe: bool = False     # FS_GCS_ENABLE
    gcs_failsafe_timeout: float = 5.0  # FS_GCS_TIMEOUT
    failsafe_delay: float = 1.5    # FS_TIMEOUT
    signing_key: bytes | None = None
    battery_capacity_mah: float = 5000.0
    # ArduPilot's input and output calibration (skid frame): RCn_MIN/TRIM/MAX/DZ, SERVOn_MIN/TRIM/MAX
    rc_min: int = OUT_MIN
    rc_trim: int = TRIM
    rc_max: int = OUT_MAX
    rc_dead_zone: int = RC_DEAD_ZONE
    servo_min: int = OUT_MIN
    servo_trim: int = TRIM
    servo_max: int = OUT_MAX
    slew: float = THROTTLE_SLEW     # MOT_SLEWRATE, %/s
    cruise_speed: float = CRUISE_SPEED        # CRUISE_SPEED m/s ...
    cruise_throttle: float = CRUISE_THROTTLE  # ... at CRUISE_THROTTLE %
    top_speed: float | None = None  # the vehicle's real wheel speed at full output (None: as cruise says)
    # Pre-arm checks: arming (without the force code) is refused until this long after boot, with
    # the reason in a STATUSTEXT that follows the FAILED acknowledgement by statustext_delay
    # (ArduPilot: 1.7 ms after; a freshly booted SITL refuses for about 26 s).
    prearm_time: float = 0.0
    prearm_failure: str = "Gyros inconsistent"
    statustext_delay: float = 0.0017


class FakeRoverBoard:
    """The firmware core: `feed(data, now)` and `poll(now) -> list[bytes]` (one frame per item)."""

    def __init__(self, world: WorldView, config: FakeBoardConfig | None = None) -> None:
        self.world = world
        self.cfg = cfg = config or FakeBoardConfig()
        self._out: list[bytes] = []
        self._deferred: list[Any] | None = None
        self.mav = mavlink.MAVLink(self, srcSystem=cfg.sysid, srcComponent=cfg.compid)
        self.mav.robust_parsing = True
        if cfg.signing_key is not None:
            s = self.mav.signing
            s.secret_key = cfg.signing_key
            s.sign_outgoing = True
            s.timestamp = int((time.time() - 1420070400) * 100_000)
            s.allow_unsigned_callback = lambda _mav, msgid: msgid in UNSIGNED_OK
        self.armed = False
        self.mode = INITIALISING if cfg.boot_time > 0 else cfg.initial_mode
        self.overrides = OverrideTable(timeout=cfg.override_timeout)
        rc = RcInput(cfg.rc_min, cfg.rc_trim, cfg.rc_max, cfg.rc_dead_zone)
        out = ServoOutput(cfg.servo_min, cfg.servo_trim, cfg.servo_max)
        self.mixer = SkidMixer(rc, rc, out, out, slew=cfg.slew)
        self.top_speed = cfg.top_speed if cfg.top_speed is not None else \
            cfg.cruise_speed / (cfg.cruise_throttle / 100.0)
        self._later: list[tuple[float, Any]] = []  # messages due a little after the ones they follow
        self.servo: dict[int, int] = {1: TRIM, 3: TRIM}  # DO_SET_SERVO values (persist, no timeout)
        self.outputs: list[int] = [TRIM, 0, TRIM] + [0] * 13
        self.intervals: dict[str, float] = {}
        self._next_due: dict[str, float] = {}
        self._t0: float | None = None
        self._last: float | None = None
        self._next_hb = 0.0
        self.gcs_seen: float | None = None
        self._failsafe_since: float | None = None
        self.failsafe = False
        self.consumed_mah = 0.0
        self.current_a = 0.0
        # What arrived, for tests: (time, message name, fields) and (time, command, params, result).
        # bounded, and small: each record holds a decoded message (about 1 KB), and a fake may run for hours
        self.received: deque[tuple[float, str, dict[str, Any]]] = deque(maxlen=3000)
        self.commands: deque[tuple[float, int, tuple[float, ...], int]] = deque(maxlen=2000)
        self.bad_frames = 0
        self.rejected = 0
        self.ignored_overrides = 0
        if cfg.default_stream_hz > 0:
            for group in STREAM_GROUPS.values():
                for name in group:
                    self.intervals[name] = 1.0 / cfg.default_stream_hz

    # pymavlink writes packed frames here
    def write(self, data: bytes) -> None:
        self._out.append(bytes(data))

    # ---- input ---------------------------------------------------------------
    def feed(self, data: bytes, now: float) -> None:
        self._clock(now)
        try:
            msgs = self.mav.parse_buffer(data) or []
        except mavlink.MAVError as exc:  # robust parsing should not raise; never let a frame kill the board
            log.debug("fake board: parse error %s", exc)
            self.bad_frames += 1
            return
        for m in msgs:
            kind = m.get_type()
            if kind == "BAD_DATA":
                if "signature" in str(getattr(m, "reason", "")):
                    self.rejected += 1
                else:
                    self.bad_frames += 1
                continue
            if kind == "UNKNOWN" or kind.startswith("UNKNOWN"):
                continue
            self.received.append((now, kind, m.to_dict()))
            fn = getattr(self, "_on_" + kind.lower(), None)
            if fn is not None:
                fn(m, now)

    def _for_me(self, target_system: int, target_component: int | None = None) -> bool:
        if target_system not in (0, self.cfg.sysid):
            return False
        return target_component is None or target_component in (0, self.cfg.compid)

    def _on_heartbeat(self, m: Any, now: float) -> None:
        if m.get_srcSystem() == self.cfg.gcs_sysid:
            self._gcs_contact(now)

    def _gcs_contact(self, now: float) -> None:
        self.gcs_seen = now
        if self.failsafe:
            self.failsafe = False
            self._statustext(6, "GCS Failsafe Cleared")

    def _on_rc_channels_override(self, m: Any, now: float) -> None:
        if m.get_srcSystem() != self.cfg.gcs_sysid or not self._for_me(m.target_system, m.target_component):
            self.ignored_overrides += 1  # only the GCS id may override [sheet section 2]
            return
        self._gcs_contact(now)
        self.overrides.apply([getattr(m, f"chan{i}_raw") for i in range(1, 19)], now)

    def _on_set_mode(self, m: Any, now: float) -> None:
        if not self._for_me(m.target_system):
            return
        ok = bool(m.base_mode & 1) and self._set_mode(int(m.custom_mode))
        self._send(self.mav.command_ack_encode(11, ACCEPTED if ok else FAILED, 0, 0,
                                               m.get_srcSystem(), m.get_srcComponent()))

    def _on_request_data_stream(self, m: Any, now: float) -> None:
        if not self._for_me(m.target_system, m.target_component):
            return
        groups = STREAM_GROUPS.keys() if m.req_stream_id == 0 else [m.req_stream_id]
        for g in groups:
            for name in STREAM_GROUPS.get(g, ()):
                if m.start_stop and m.req_message_rate > 0:
                    self.intervals[name] = 1.0 / m.req_message_rate
                else:
                    self.intervals.pop(name, None)

    def _on_param_request_list(self, m: Any, now: float) -> None:
        if not self._for_me(m.target_system, m.target_component):
            return
        params = self._params()
        for i, (name, value) in enumerate(params):
            self._send(self.mav.param_value_encode(name.encode(), value, 9, len(params), i))

    def _on_param_request_read(self, m: Any, now: float) -> None:
        if not self._for_me(m.target_system, m.target_component):
            return
        params = self._params()
        pid = m.param_id if isinstance(m.param_id, str) else m.param_id.decode(errors="replace")
        for i, (name, value) in enumerate(params):
            if i == m.param_index or name == pid.rstrip("\x00"):
                self._send(self.mav.param_value_encode(name.encode(), value, 9, len(params), i))
                return

    def _params(self) -> list[tuple[str, float]]:
        """The parameters the fake has, by current ArduPilot names (MAV_SYSID, MAV_GCS_SYSID: renamed from
        SYSID_THISMAV, SYSID_MYGCS)."""
        c = self.cfg
        functions = {"skid": (73.0, 74.0), "passthrough": (51.0, 53.0), "servo": (0.0, 0.0)}[c.frame]
        out = [("MAV_SYSID", float(c.sysid)), ("MAV_GCS_SYSID", float(c.gcs_sysid)),
               ("RC_OVERRIDE_TIME", float(c.override_timeout)), ("SERVO1_FUNCTION", functions[0]),
               ("SERVO3_FUNCTION", functions[1]), ("FS_GCS_ENABLE", float(c.gcs_failsafe)),
               ("INITIAL_MODE", float(c.initial_mode)), ("CRUISE_SPEED", float(c.cruise_speed)),
               ("CRUISE_THROTTLE", float(c.cruise_throttle)), ("MOT_SLEWRATE", float(c.slew))]
        for ch in (1, 3):
            out += [(f"RC{ch}_MIN", float(c.rc_min)), (f"RC{ch}_TRIM", float(c.rc_trim)),
                    (f"RC{ch}_MAX", float(c.rc_max)), (f"RC{ch}_DZ", float(c.rc_dead_zone)),
                    (f"SERVO{ch}_MIN", float(c.servo_min)), (f"SERVO{ch}_TRIM", float(c.servo_trim)),
                    (f"SERVO{ch}_MAX", float(c.servo_max))]
        return out

    def prearm_ok(self, now: float) -> bool:
        """Whether the arming checks pass now (the board has been up for prearm_time)."""
        return self.mode != INITIALISING and self._t0 is not None and now - self._t0 >= self.cfg.prearm_time

    def _on_command_int(self, m: Any, now: float) -> None:
        """COMMAND_INT carries the same commands with x, y as integers; it gets the same COMMAND_ACK."""
        self._on_command_long(m, now, (m.param1, m.param2, m.param3, m.param4, float(m.x), float(m.y), m.z))

    def _on_command_long(self, m: Any, now: float, params: tuple[float, ...] | None = None) -> None:
        if not self._for_me(m.target_system, m.target_component):
            return
        if params is None:
            params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        self._deferred = []  # the trace shows the ACK before the "Throttle armed" text it causes
        try:
            result = self._command(int(m.command), params, now)
        finally:
            deferred, self._deferred = self._deferred, None
        self.commands.append((now, int(m.command), params, result))
        self._send(self.mav.command_ack_encode(int(m.command), result, 0, 0,
                                               m.get_srcSystem(), m.get_srcComponent()))
        for msg in deferred:
            self._send(msg)

    def _command(self, cmd: int, p: tuple[float, ...], now: float) -> int:
        if cmd == 400:  # COMPONENT_ARM_DISARM
            if self.mode == INITIALISING:
                return TEMP_REJECTED
            if p[0] == 1.0:
                if not self.armed and int(p[1]) != ARM_FORCE and not self.prearm_ok(now):
                    # refused; the reason follows the acknowledgement, as ArduPilot sends it
                    msg = self.mav.statustext_encode(2, f"Arm: {self.cfg.prearm_failure}".encode()[:50])
                    self._later.append((now + self.cfg.statustext_delay, msg))
                    return FAILED
                if not self.armed:
                    self.armed = True
                    self._statustext(6, "Throttle armed")
                return ACCEPTED
            if p[0] == 0.0:
                if self.armed:
                    self.armed = False
                    self._statustext(6, "Throttle disarmed")
                return ACCEPTED
            return DENIED
        if cmd == 176:  # DO_SET_MODE
            if self.mode == INITIALISING:
                return TEMP_REJECTED
            return ACCEPTED if int(p[0]) & 1 and self._set_mode(int(p[1])) else FAILED
        if cmd == 183:  # DO_SET_SERVO: only outputs with no motor function [sheet 5.3]
            ch, us = int(p[0]), int(p[1])
            if not 1 <= ch <= 16:
                return FAILED
            if ch in (1, 3) and self.cfg.frame != "servo":
                self._statustext(3, f"ServoRelayEvent: Channel {ch} is already in use")
                return FAILED
            self.servo[ch] = us
            return ACCEPTED
        if cmd == 511:  # SET_MESSAGE_INTERVAL
            name = next((n for n, i in MSG_IDS.items() if i == int(p[0])), None)
            if name is None:
                return FAILED
            if p[1] < 0:
                self.intervals.pop(name, None)
            else:
                self.intervals[name] = 1.0 if p[1] == 0 else p[1] / 1e6
            return ACCEPTED
        if cmd == 512:  # REQUEST_MESSAGE
            name = next((n for n, i in MSG_IDS.items() if i == int(p[0])), None)
            if name is None:
                return FAILED
            self._emit(name, now)
            return ACCEPTED
        return UNSUPPORTED  # includes DO_SET_ACTUATOR (187), as ArduPilot answers it

    def _set_mode(self, mode: int) -> bool:
        if mode not in MODES:
            return False
        self.mode = mode
        return True

    # ---- output --------------------------------------------------------------
    def poll(self, now: float) -> list[bytes]:
        self._clock(now)
        c = self.cfg
        boot = now - self._t0
        if self.mode == INITIALISING and boot >= c.boot_time:
            self.mode = c.initial_mode
            self._heartbeat()  # the trace shows one at once with "ArduPilot Ready", off the 1 Hz grid
            self._statustext(6, "ArduPilot Ready")
        dt = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        self._failsafe_check(now)
        due = [m for t, m in self._later if t <= now]
        self._later = [(t, m) for t, m in self._later if t > now]
        for msg in due:
            self._send(msg)
        self._update_outputs(now, dt)
        if now >= self._next_hb:
            self._heartbeat()
            self._next_hb = now + 1.0
        for name, interval in list(self.intervals.items()):
            due = self._next_due.get(name, now)
            if now >= due:
                self._emit(name, now)
                self._next_due[name] = max(due + interval, now)  # no burst after a gap
        out, self._out = self._out, []
        return out

    def _clock(self, now: float) -> None:
        if self._t0 is None:
            self._t0 = now
            self._next_hb = now

    def _failsafe_check(self, now: float) -> None:
        c = self.cfg
        if not c.gcs_failsafe or self.gcs_seen is None or self.failsafe:
            return
        if now - self.gcs_seen > c.gcs_failsafe_timeout:
            if self._failsafe_since is None:
                self._failsafe_since = now
            elif now - self._failsafe_since >= c.failsafe_delay and self.mode != 4:
                self.failsafe = True
                self._failsafe_since = None
                self._statustext(2, "GCS Failsafe")
                self.overrides.clear()
                self.mode = 4  # FS_ACTION 2: Hold
        else:
            self._failsafe_since = None

    def rc_in(self, ch: int, now: float) -> int:
        """What the board uses as RC input on `ch`: the override while live, else the receiver."""
        v = self.overrides.active(ch, now)
        if v is not None:
            return v
        return RECEIVER_DEFAULT[ch - 1] if ch <= 8 else 0

    def commanded_wheels(self, now: float) -> tuple[float, float]:
        """(v m/s, w rad/s) the outputs are heading for now: what they would settle on for the current RC
        input (after the override timeout, disarm and mode), before the throttle slew. For monitors on the
        fake's side."""
        c = self.cfg
        if c.frame == "skid":
            m = self.mixer
            if not (self.armed and self.mode in PILOT_MODES):
                return 0.0, 0.0
            thr = m.throttle_in.angle(self.rc_in(3, now), THROTTLE_HIGH) / 100.0
            steer = m.steering_in.angle(self.rc_in(1, now), STEERING_HIGH) / STEERING_HIGH
            total = abs(thr) + abs(steer)
            if total > 1.0:
                thr, steer = thr / total, steer / total
            sl = m.left_out.fraction(m.left_out.pwm(thr + steer)) * self.top_speed
            sr = m.right_out.fraction(m.right_out.pwm(thr - steer)) * self.top_speed
        else:
            if c.frame == "passthrough":
                left, right = self.rc_in(1, now), self.rc_in(3, now)
            else:
                left, right = self.servo.get(1, TRIM), self.servo.get(3, TRIM)
            sl, sr = c.left.speed(left), c.right.speed(right)
        return (sl + sr) / 2.0, (sr - sl) / self.world.body.wheel_base

    def _update_outputs(self, now: float, dt: float) -> None:
        c = self.cfg
        if c.frame == "skid":
            active = self.armed and self.mode in PILOT_MODES
            left, right = self.mixer.step(self.rc_in(3, now), self.rc_in(1, now), active, dt)
        elif c.frame == "passthrough":
            left, right = self.rc_in(1, now), self.rc_in(3, now)
        else:
            left, right = self.servo.get(1, TRIM), self.servo.get(3, TRIM)
        self.outputs[0], self.outputs[2] = left, right
        for ch, us in self.servo.items():
            if ch not in (1, 3):
                self.outputs[ch - 1] = us
        body = self.world.body
        if c.frame == "skid":  # ArduPilot's outputs: a share of the vehicle's top speed
            body.command_wheels(self.mixer.left_out.fraction(left) * self.top_speed,
                                self.mixer.right_out.fraction(right) * self.top_speed)
        else:  # a plain motor board: the robot's own measured calibration
            body.command_wheels(c.left.speed(left), c.right.speed(right))
        load = (abs(left - TRIM) + abs(right - TRIM)) / 800.0  # 0..1
        self.current_a = 0.5 * load * 30.0  # ~13 A at the trace's 1740 us (SYS_STATUS 1300 cA)
        self.consumed_mah += self.current_a * dt * 1000.0 / 3600.0

    def _send(self, msg: Any) -> None:
        self.mav.send(msg)

    def _heartbeat(self) -> None:
        base = 1 | 64 | (128 if self.armed else 0)  # CUSTOM_MODE_ENABLED | MANUAL_INPUT_ENABLED (trace: 65/193)
        if self.mode == 15:
            base |= 8
        elif self.mode == 10:
            base |= 4
        status = 2 if self.mode == INITIALISING else 4  # trace: CALIBRATING while booting, then ACTIVE
        self._send(self.mav.heartbeat_encode(10, 3, base, self.mode, status))

    def _statustext(self, severity: int, text: str) -> None:
        msg = self.mav.statustext_encode(severity, text.encode()[:50])
        if self._deferred is not None:
            self._deferred.append(msg)
        else:
            self._send(msg)

    def _emit(self, name: str, now: float) -> None:
        ms = int((now - self._t0) * 1000) & 0xFFFFFFFF
        body = self.world.body
        if name == "HEARTBEAT":
            self._heartbeat()
        elif name == "SERVO_OUTPUT_RAW":
            o = self.outputs
            self._send(self.mav.servo_output_raw_encode((ms * 1000) & 0xFFFFFFFF, 0, *o[:16]))
        elif name == "RC_CHANNELS":
            ch = [self.rc_in(i, now) for i in range(1, 19)]
            self._send(self.mav.rc_channels_encode(ms, 8, *ch, 255))
        elif name == "SYS_STATUS":
            volts, frac = self._battery()
            health = PREARM_CHECK if self.armed or self.prearm_ok(now) else 0
            self._send(self.mav.sys_status_encode(PREARM_CHECK, PREARM_CHECK, health, 0, int(volts * 1000),
                                                  int(self.current_a * 100), int(frac * 100), 0, 0, 0, 0, 0, 0))
        elif name == "POWER_STATUS":
            self._send(self.mav.power_status_encode(5000, 0, 0))
        elif name == "BATTERY_STATUS":
            volts, frac = self._battery()
            cells = [int(volts * 1000)] + [65535] * 9
            self._send(self.mav.battery_status_encode(0, 0, 0, 32767, cells, int(self.current_a * 100),
                                                      int(self.consumed_mah), 0, int(frac * 100), 0, 1))
        elif name == "ATTITUDE":
            self._send(self.mav.attitude_encode(ms, 0.0, 0.0, -body.theta, 0.0, 0.0, -body.w))
        elif name == "LOCAL_POSITION_NED":
            if self.cfg.board_pose:
                vx, vy = body.v * math.cos(body.theta), body.v * math.sin(body.theta)
                self._send(self.mav.local_position_ned_encode(ms, body.x, -body.y, 0.0, vx, -vy, 0.0))
        elif name == "VFR_HUD":
            heading = int(math.degrees(-body.theta)) % 360
            thr = int(abs(self.mixer.throttle))
            self._send(self.mav.vfr_hud_encode(0.0, abs(body.v), heading, thr, 0.0, 0.0))
        elif name == "DISTANCE_SENSOR":
            for s in self.cfg.sensors:
                self._send(self.mav.distance_sensor_encode(ms, s.min_cm, s.max_cm, self._range_cm(s),
                                                           1, s.id, s.orientation, 255))

    def _battery(self) -> tuple[float, float]:
        frac = max(0.0, 1.0 - self.consumed_mah / self.cfg.battery_capacity_mah)
        return 12.6 - 0.014 * self.current_a - 1.6 * (1.0 - frac), frac  # 3S pack, 14 mOhm as in the trace

    def _range_cm(self, s: FakeSensor) -> int:
        body = self.world.body
        c, si = math.cos(body.theta), math.sin(body.theta)
        x = body.x + s.x * c - s.y * si
        y = body.y + s.x * si + s.y * c
        angle = body.theta + _ORIENT_ANGLE.get(s.orientation, 0.0)
        d = self.world.raycast(x, y, angle, s.max_cm / 100.0)
        if d is None:
            return s.max_cm  # nothing in range: ArduPilot reports the maximum
        return int(max(s.min_cm, min(s.max_cm, round(d * 100))))


def make_fake(world: WorldView, config: Any = None) -> FakeRoverBoard:
    """The fake MAVLink PWM board core for the simulation runner and `robot fake mavlink-pwm`.

    `config` is a FakeBoardConfig, None (defaults: an ArduPilot skid-steer Rover), or the robot's
    `mavlink-pwm` device section, which sets the board up to match it (fakes.mavlink_pwm.board_config).
    """
    if config is not None and not isinstance(config, FakeBoardConfig):
        from fakes.mavlink_pwm.board_config import board_config_for

        config = board_config_for(config)
    return FakeRoverBoard(world, config)
