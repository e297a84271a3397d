"""What the board reports, folded into a `BaseState`: sans-I/O, fed decoded messages and the time.

Pose comes from LOCAL_POSITION_NED + ATTITUDE while the board sends them
("board"), otherwise from dead reckoning: integrating the speeds the
SERVO_OUTPUT_RAW read-back gives through the calibration (so the board's
ramp and override timeout are in it), or the commanded speeds before any
read-back ("dead-reckoning"). NED is mapped to our floor frame as x = north,
y = -east, theta = -yaw (a right-handed frame with z up).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import Any

from drivers.mavlink_pwm import mixer, models
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from core.types import BaseState, Pose2D, RangeReading

log = logging.getLogger(__name__)

BOARD_POSE_FRESH = 1.0  # s: a LOCAL_POSITION_NED older than this no longer counts as the pose source


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


@dataclass
class BoardStatus:
    """The board's heartbeat as last heard, its pre-arm state (SYS_STATUS) and the parameters it sent."""

    heard_at: float | None = None
    armed: bool = False
    custom_mode: int | None = None
    system_status: int = 0
    mav_type: int = 0
    autopilot: int = 0
    mavlink_version: int = 0
    prearm_reported: bool = False  # the board's SYS_STATUS carries the pre-arm check bit
    prearm_good: bool = False      # ... and says the checks pass
    params: dict[str, float] = field(default_factory=dict)

    def on_sys_status(self, m: Any) -> None:
        """The pre-arm bit of SYS_STATUS: present and enabled while the board runs its arming checks,
        healthy once they pass (MAV_SYS_STATUS_PREARM_CHECK [mavlink common.xml]; the recorded ArduPilot
        session shows it unhealthy until the board could arm)."""
        bit = models.SYS_STATUS_PREARM_CHECK
        if m.onboard_control_sensors_present & bit:
            self.prearm_reported = True
            self.prearm_good = bool(m.onboard_control_sensors_health & bit)

    def on_param_value(self, m: Any) -> None:
        name = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode("ascii", "replace")
        self.params[name.rstrip("\x00")] = float(m.param_value)


@dataclass
class Telemetry:
    """Folds telemetry messages from the target board into state; ignores everyone else's."""

    config: MavlinkPwmConfig
    status: BoardStatus = field(default_factory=BoardStatus)
    servo_us: tuple[int, ...] = ()
    battery_voltage: float | None = None
    battery_fraction: float | None = None
    ranges: dict[int, RangeReading] = field(default_factory=dict)
    statustext: list[str] = field(default_factory=list)
    last_packet: float | None = None
    commanded: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        self._mounts = {m.id: m for m in self.config.ranges}
        self._pose = Pose2D()
        self._v = 0.0
        self._w = 0.0
        self._dr_time: float | None = None
        self._board_pose_at: float | None = None
        self._ned: tuple[float, float] | None = None
        self._yaw: float | None = None
        self._yaw_at: float | None = None
        self._readback = False
        self._prefer_commanded = False  # set with the board's scale: see use_output_calibration
        self._stale_pose_logged = False

    # ---- input -----------------------------------------------------------
    def handle(self, msg: Any, now: float) -> None:
        """Fold one decoded message (already known to come from the target board)."""
        self.advance(now)
        self.last_packet = now
        kind = msg.get_type()
        fn = getattr(self, "_on_" + kind.lower(), None)
        if fn is not None:
            fn(msg, now)

    def _on_heartbeat(self, m: Any, now: float) -> None:
        st = self.status
        st.heard_at = now
        st.armed = bool(m.base_mode & models.MODE_FLAG_SAFETY_ARMED)
        st.custom_mode = int(m.custom_mode)
        st.system_status = int(m.system_status)
        st.mav_type = int(m.type)
        st.autopilot = int(m.autopilot)
        st.mavlink_version = int(m.mavlink_version)

    def _on_servo_output_raw(self, m: Any, now: float) -> None:
        if getattr(m, "port", 0) != 0:
            return  # AUX group: our motors are on MAIN 1-8
        self.servo_us = tuple(int(getattr(m, f"servo{i}_raw", 0) or 0) for i in range(1, 17))
        cfg = self.config
        lu = self._output(cfg.left.channel)
        ru = self._output(cfg.right.channel)
        if lu and ru:  # 0 = output not driven
            self._v, self._w = mixer.unmix(lu, ru, cfg.wheel_base, cfg.left, cfg.right)
            self._readback = True

    def _output(self, ch: int) -> int:
        return self.servo_us[ch - 1] if 0 < ch <= len(self.servo_us) else 0

    def use_output_calibration(self, left: Any, right: Any) -> None:
        """Read SERVO_OUTPUT_RAW back through these calibrations (the board's own scale, read at open).

        With the board's scale the driver dithers between whole percents faster than SERVO_OUTPUT_RAW is
        sampled, so one read-back is biased to one side of the dither; the driver then sets `commanded` to
        what each pulse it sends gives on the board, integrated over the time it is in force; a board that is
        not driving by pilot input at all (disarmed, or in a mode that ignores it: HOLD after a failsafe)
        counts as stopped. (An all-trim read-back is no sign of that: a dither below one percent is trim
        half the time.)
        """
        self.config = replace(self.config, left=left, right=right)
        self._prefer_commanded = True

    def _on_sys_status(self, m: Any, now: float) -> None:
        self.status.on_sys_status(m)
        if m.voltage_battery not in (0, 65535):  # UINT16_MAX = not sent [mavlink common.xml]
            self.battery_voltage = m.voltage_battery / 1000.0
        if m.battery_remaining >= 0:
            self.battery_fraction = m.battery_remaining / 100.0

    def _on_battery_status(self, m: Any, now: float) -> None:
        if getattr(m, "id", 0) != 0:
            return
        cells = [c for c in m.voltages if c not in (65535,)]
        if cells and sum(cells) > 0:
            self.battery_voltage = sum(cells) / 1000.0
        if m.battery_remaining >= 0:
            self.battery_fraction = m.battery_remaining / 100.0

    def _on_distance_sensor(self, m: Any, now: float) -> None:
        mount = self._mounts.get(int(m.id))
        if mount is not None and mount.angle_deg is not None:
            angle = math.radians(mount.angle_deg)
        elif int(m.orientation) in models.ORIENTATION_ANGLE:
            angle = models.ORIENTATION_ANGLE[int(m.orientation)]
        else:
            return  # up/down/custom: not a floor-plane range
        max_range = max(m.max_distance, 1) / 100.0  # cm -> m
        cur = int(m.current_distance)
        distance = None if cur <= 0 or cur >= m.max_distance else cur / 100.0
        self.ranges[int(m.id)] = RangeReading(
            angle=angle, distance=distance, x=mount.x if mount else 0.0, y=mount.y if mount else 0.0,
            max_range=max_range, fov=math.radians(mount.fov_deg) if mount else math.radians(30.0))

    def _on_local_position_ned(self, m: Any, now: float) -> None:
        self._ned = (float(m.x), -float(m.y))
        self._board_pose_at = now

    def _on_attitude(self, m: Any, now: float) -> None:
        self._yaw = -float(m.yaw)
        self._yaw_at = now
        if not self._readback:
            self._w = -float(m.yawspeed)

    def _on_statustext(self, m: Any, now: float) -> None:
        text = m.text if isinstance(m.text, str) else bytes(m.text).decode("ascii", "replace")
        text = text.rstrip("\x00")
        level = logging.WARNING if m.severity <= 4 else logging.INFO
        log.log(level, "board says: %s", text)
        self.statustext = (self.statustext + [text])[-5:]

    # ---- dead reckoning ----------------------------------------------------
    def advance(self, now: float) -> None:
        """Integrate the dead-reckoned pose up to `now` with the speeds known so far."""
        if self._dr_time is None:
            self._dr_time = now
            return
        dt = now - self._dr_time
        if dt <= 0:
            return
        self._dr_time = now
        v, w = self._speeds()
        p = self._pose
        th = self._yaw if (self._yaw is not None) else p.theta
        if abs(w) < 1e-9:
            x, y = p.x + v * dt * math.cos(th), p.y + v * dt * math.sin(th)
        else:
            th2 = th + w * dt
            x = p.x + v / w * (math.sin(th2) - math.sin(th))
            y = p.y - v / w * (math.cos(th2) - math.cos(th))
        self._pose = Pose2D(x, y, _wrap(th + w * dt))

    def _speeds(self) -> tuple[float, float]:
        if self._prefer_commanded:
            st = self.status
            driving = st.armed and st.custom_mode in models.PILOT_INPUT_MODES
            return self.commanded if driving else (0.0, 0.0)
        return (self._v, self._w) if self._readback else self.commanded

    # ---- output ------------------------------------------------------------
    def board_pose_fresh(self, now: float) -> bool:
        return self._board_pose_at is not None and now - self._board_pose_at <= BOARD_POSE_FRESH

    def snapshot(self, now: float, extra: dict[str, Any]) -> BaseState:
        """The state as of the newest packet (timestamp = its arrival time, or `now` before any)."""
        cfg = self.config
        use_board = cfg.pose_source != "dead-reckoning" and self.board_pose_fresh(now) and self._ned is not None
        if cfg.pose_source in ("board", "auto") and not use_board and self._ned is not None:
            # a board that gives a pose is not dead-reckoned behind its back when that pose goes stale (an
            # estimate from pulses misses the vehicle's inertia and slip): the last pose is held, and said
            use_board = True
            if not self._stale_pose_logged:
                self._stale_pose_logged = True
                log.warning("the board's pose is %.1f s old; holding it rather than dead reckoning",
                            now - (self._board_pose_at or now))
        elif use_board:
            self._stale_pose_logged = False
        if use_board:
            theta = self._yaw if self._yaw is not None else self._pose.theta
            pose, source = Pose2D(self._ned[0], self._ned[1], _wrap(theta)), "board"
        else:
            pose, source = self._pose, "dead-reckoning"
        v, w = self._speeds()
        st = self.status
        ex = {"servo_us": self.servo_us, "armed": st.armed, "mode": st.custom_mode,
              "mode_name": models.ROVER_MODES.get(st.custom_mode, str(st.custom_mode)),
              "system_status": st.system_status, "statustext": tuple(self.statustext)}
        ex.update(extra)
        return BaseState(timestamp=self.last_packet if self.last_packet is not None else now,
                         pose=pose, v=v, w=w, ranges=tuple(self.ranges[k] for k in sorted(self.ranges)),
                         battery_voltage=self.battery_voltage, battery_fraction=self.battery_fraction,
                         motors_enabled=st.armed, pose_source=source, extra=ex)
