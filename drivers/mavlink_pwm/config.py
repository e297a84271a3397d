"""Config section of the MAVLink PWM motor board (`base: {type: mavlink-pwm, ...}`), validated by core.schema."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from core.schema import spec

CONNECTION_PREFIXES = ("udpin:", "udpout:", "udp:", "udpbcast:", "tcp:", "tcpin:")


@dataclass(frozen=True)
class ChannelCalibration:
    """How one PWM channel moves one motor (or, for `steering`, the turn rate); measure it on the robot."""

    channel: int = spec(1, ge=1, le=18, doc="RC channel (rc-override) or output number (servo), 1-based")
    neutral_us: int = spec(1500, ge=800, le=2200, doc="pulse that stops the motor (the output's trim)",
                           unit="us")
    deadband_us: int = spec(0, ge=0, le=300, doc="half-width of the band around neutral where the motor "
                                                 "does not turn (ESC / H-bridge neutral band)", unit="us")
    min_us: int = spec(1100, ge=500, le=2500, doc="lowest pulse ever sent (ArduPilot SERVOn_MIN default 1100)",
                       unit="us")
    max_us: int = spec(1900, ge=500, le=2500, doc="highest pulse ever sent (ArduPilot SERVOn_MAX default 1900)",
                       unit="us")
    inverted: bool = spec(False, doc="motor turns backward for pulses above neutral (mirror-mounted)")
    speed_per_us: float = spec(0.00125, gt=0.0, le=1.0,
                               doc="measured speed gained per microsecond beyond the deadband: m/s for a "
                                   "wheel or throttle, rad/s for steering", unit="(m/s or rad/s)/us")

    def __post_init__(self) -> None:
        if not self.min_us < self.neutral_us - self.deadband_us:
            raise ValueError(f"min_us ({self.min_us}) must be below neutral_us - deadband_us "
                             f"({self.neutral_us - self.deadband_us})")
        if not self.neutral_us + self.deadband_us < self.max_us:
            raise ValueError(f"max_us ({self.max_us}) must be above neutral_us + deadband_us "
                             f"({self.neutral_us + self.deadband_us})")


@dataclass(frozen=True)
class RangeMount:
    """Where a DISTANCE_SENSOR with this `id` sits on the body; angle from its orientation field if not given."""

    id: int = spec(ge=0, le=255, doc="DISTANCE_SENSOR id")
    angle_deg: float | None = spec(None, ge=-180.0, le=180.0, doc="pointing direction, CCW from forward "
                                                                  "(null: from the message's orientation)",
                                   unit="deg")
    x: float = spec(0.0, doc="position ahead of the body centre", unit="m")
    y: float = spec(0.0, doc="position left of the body centre", unit="m")
    fov_deg: float = spec(30.0, gt=0.0, le=180.0, doc="beam width", unit="deg")


def _cal(channel: int, speed_per_us: float = 0.00125) -> ChannelCalibration:
    return ChannelCalibration(channel=channel, speed_per_us=speed_per_us)


@dataclass(frozen=True)
class MavlinkPwmConfig:
    """A two-motor base driven by PWM from an ArduPilot Rover or a small board speaking MAVLink."""

    type: Literal["mavlink-pwm"] = "mavlink-pwm"
    port: str = spec("/dev/ttyACM0", doc="serial device or pyserial URL, or a MAVLink connection string: "
                                         "udpin:0.0.0.0:14550, udpout:host:14550, tcp:host:5760")
    baud: int = spec(115200, ge=1200, le=3_000_000, doc="serial baud rate (USB ignores it; telemetry "
                                                        "radios usually 57600)", unit="baud")
    fake: bool = spec(False, doc="run the real driver against the byte-level fake over a pseudo-terminal "
                                 "in the simulated world")
    mixing: Literal["board", "host"] = spec("board", doc="board: send throttle and steering, the board "
                                                         "mixes (ArduPilot skid steering); host: mix here "
                                                         "into left/right pulses")
    method: Literal["rc-override", "servo"] = spec("rc-override", doc="RC_CHANNELS_OVERRIDE (refreshed, "
                                                                      "times out on the board) or DO_SET_SERVO "
                                                                      "(outputs with no function; no board "
                                                                      "timeout)")
    left: ChannelCalibration = spec(default_factory=lambda: _cal(1), doc="left motor channel (host mixing; "
                                                                        "also reads SERVO_OUTPUT_RAW back)")
    right: ChannelCalibration = spec(default_factory=lambda: _cal(3), doc="right motor channel")
    throttle: ChannelCalibration = spec(default_factory=lambda: _cal(3), doc="throttle RC channel (board "
                                                                            "mixing; ArduPilot RCMAP default 3)")
    steering: ChannelCalibration = spec(default_factory=lambda: _cal(1, 0.0075),
                                        doc="steering RC channel (board mixing; default 1); speed_per_us "
                                            "in rad/s (0.0075: a 0.3 m base whose wheels "
                                            "gain 0.00125 m/s per us, mixed as ArduPilot does)")
    wheel_base: float = spec(0.3, gt=0.0, le=5.0, doc="distance between the wheel contact lines", unit="m")
    max_v: float = spec(0.5, gt=0.0, le=10.0, doc="speed limit drive() clips to", unit="m/s")
    max_w: float = spec(2.0, gt=0.0, le=20.0, doc="turn-rate limit drive() clips to", unit="rad/s")
    source_system: int = spec(255, ge=1, le=255, doc="our system id: ArduPilot takes RC overrides only "
                                                     "from its GCS id (MAV_GCS_SYSID, SYSID_MYGCS in older "
                                                     "firmware; 255)")
    source_component: int = spec(190, ge=1, le=255, doc="our component id (190 mission planner, 191 "
                                                        "onboard computer); 0 is not a valid source")
    target_system: int = spec(1, ge=0, le=255, doc="the board's system id (MAV_SYSID, SYSID_THISMAV in "
                                                   "older firmware); 0: the first vehicle heard")
    target_component: int = spec(1, ge=0, le=255, doc="the board's component id (1 = autopilot)")
    mode: int | None = spec(0, ge=0, le=255, doc="custom mode to set at open (Rover 0 = MANUAL); null: "
                                                 "leave the board's mode alone")
    arm: bool = spec(True, doc="arm the board at open (COMMAND_LONG 400)")
    force_arm: bool = spec(False, doc="arm with the force code 21196, skipping the board's arming checks")
    disarm_on_close: bool = spec(True, doc="disarm after the neutral pulses at close")
    heartbeat_period: float = spec(1.0, gt=0.05, le=5.0, doc="how often we send our heartbeat", unit="s")
    heartbeat_timeout: float = spec(3.0, gt=0.1, le=60.0, doc="board heartbeat silence after which the "
                                                              "motors go to neutral", unit="s")
    connect_timeout: float = spec(10.0, gt=0.0, le=120.0, doc="how long open() waits for the board's "
                                                              "first heartbeat", unit="s")
    command_timeout: float = spec(2.0, gt=0.0, le=30.0, doc="how long to wait for a COMMAND_ACK", unit="s")
    refresh_period: float = spec(0.1, gt=0.0, le=2.0, doc="how often the current pulses are re-sent", unit="s")
    board_override_timeout: float = spec(3.0, gt=0.0, le=120.0, doc="the board's RC_OVERRIDE_TIME (3 s "
                                                                    "default); refresh_period must be well "
                                                                    "inside it", unit="s")
    stream_rate_hz: float = spec(10.0, ge=0.0, le=50.0, doc="rate asked for SERVO_OUTPUT_RAW, SYS_STATUS, "
                                                            "BATTERY_STATUS, DISTANCE_SENSOR, ATTITUDE, "
                                                            "LOCAL_POSITION_NED (0: ask nothing)", unit="Hz")
    ranges: list[RangeMount] = spec(default_factory=list, doc="mounting of DISTANCE_SENSOR ids")
    pose_source: Literal["auto", "board", "dead-reckoning"] = spec(
        "auto", doc="auto: the board's LOCAL_POSITION_NED once it sends one (a stale one is held, not "
                   "dead-reckoned), dead reckoning before")
    signing_key_file: str = spec("", doc="file holding the MAVLink 2 signing secret (64 hex digits or a "
                                         "passphrase); empty: unsigned")
    signing_key_env: str = spec("", doc="name of an environment variable holding the signing secret")
    signing_link_id: int = spec(0, ge=0, le=255, doc="link id put in our signatures")
    reconnect: bool = spec(True, doc="when the board comes back after a heartbeat loss (or reboots), set "
                                     "its mode and arm it again")
    board_scale: bool = spec(True, doc="board mixing: read the board's RC and motor output calibration "
                                       "(RCn_MIN/TRIM/MAX/DZ, SERVOn_MIN/TRIM/MAX) and its speed scale "
                                       "(CRUISE_SPEED at CRUISE_THROTTLE) at open and command pulses by "
                                       "them, stepping over the dead zone; throttle/steering speed_per_us "
                                       "and deadband_us are then not used (false: use them)")
    param_timeout: float = spec(2.0, gt=0.0, le=30.0, doc="how long open() waits for each parameter the "
                                                          "board is asked for", unit="s")
    prearm_timeout: float = spec(60.0, ge=0.0, le=600.0, doc="how long open() waits, with progress, for "
                                                             "the board's pre-arm checks to pass (the "
                                                             "SYS_STATUS pre-arm bit) before arming; a "
                                                             "freshly booted ArduPilot needs about 26 s "
                                                             "(0: arm at once)", unit="s")

    def __post_init__(self) -> None:
        if not self.port.strip():
            raise ValueError("port: empty, expected /dev/ttyACM0, a URL or udpin:/udpout:/tcp: string")
        if self.method == "servo" and self.mixing == "board":
            raise ValueError("method: servo sets outputs directly, so it needs mixing: host")
        if self.mixing == "host" and self.left.channel == self.right.channel:
            raise ValueError(f"left.channel and right.channel are both {self.left.channel}")
        if self.mixing == "board" and self.throttle.channel == self.steering.channel:
            raise ValueError(f"throttle.channel and steering.channel are both {self.throttle.channel}")
        if self.method == "servo" and max(self.left.channel, self.right.channel) > 16:
            raise ValueError("servo outputs are 1..16")
        if self.method == "rc-override" and self.refresh_period * 3 > self.board_override_timeout:
            raise ValueError(f"refresh_period ({self.refresh_period} s) must be at most a third of "
                             f"board_override_timeout ({self.board_override_timeout} s)")
        if self.refresh_period >= self.heartbeat_timeout:
            raise ValueError("refresh_period must be shorter than heartbeat_timeout")
        if self.signing_key_file and self.signing_key_env:
            raise ValueError("give signing_key_file or signing_key_env, not both")

    @property
    def is_connection_string(self) -> bool:
        """True when `port` is a MAVLink connection string (opened through pymavlink's mavutil)."""
        return self.port.startswith(CONNECTION_PREFIXES)

    @property
    def signed(self) -> bool:
        return bool(self.signing_key_file or self.signing_key_env)
