"""The `base:` config section for a Kobuki, validated by `core.schema.load`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from core.schema import spec


@dataclass(frozen=True)
class KobukiConfig:
    """A Yujin Kobuki (TurtleBot 2) base on its USB serial port (FTDI, 115200 8N1, no handshake)."""

    type: Literal["kobuki"] = "kobuki"
    port: str = spec("/dev/kobuki", doc="device path or URL: /dev/kobuki (Yujin's udev rule), /dev/ttyUSB0, "
                                        "socket://host:port (the fake's --tcp)")
    baud: int = spec(115200, ge=1200, le=4000000, doc="serial rate; every Kobuki runs at 115200", unit="baud")
    fake: bool = spec(False, doc="run the real driver against the byte-level fake over a pseudo-terminal "
                                 "in the simulated world")
    open_timeout: float = spec(2.0, gt=0.0, le=60.0, doc="how long open() waits for the first valid "
                                                          "feedback packet (the base streams at 50 Hz)", unit="s")
    identity_timeout: float = spec(1.0, ge=0.0, le=30.0, doc="how long open() asks for hardware/firmware "
                                                              "version and unique id before going on without them",
                                   unit="s")
    feedback_timeout: float = spec(0.2, gt=0.0, le=10.0, doc="no valid packet for this long = link lost: the "
                                                              "driver commands stop and logs it", unit="s")
    command_timeout: float = spec(0.6, gt=0.0, le=10.0, doc="no drive() call for this long: the driver "
                                                             "commands stop (kobuki_node's cmd_vel_timeout)",
                                  unit="s")
    refresh_interval: float = spec(0.1, gt=0.0, le=1.0, doc="resend the current base-control command at "
                                                             "least this often, well inside the base's own "
                                                             "command timeout", unit="s")
    read_timeout: float = spec(0.05, gt=0.0, le=1.0, doc="longest a single port read blocks (reader thread)",
                               unit="s")
    max_speed: float = spec(0.7, gt=0.0, le=0.7, doc="forward/backward speed limit (Kobuki spec: 0.7 m/s); "
                                                      "each wheel is also held to it", unit="m/s")
    max_turn_rate: float = spec(3.14159, gt=0.0, le=3.1416, doc="turn rate limit (Kobuki spec: 180 deg/s)",
                                unit="rad/s")
    heading: Literal["gyro", "encoders"] = spec("gyro", doc="odometry heading from the gyro (as kobuki_node "
                                                            "does by default; robust to wheel slip) or from "
                                                            "the wheel encoders")
    reconnect: bool = spec(False, doc="when the port dies, keep reopening it with back-off (real ports only) "
                                      "instead of failing the next call")
    reconnect_max_interval: float = spec(5.0, gt=0.0, le=60.0, doc="longest wait between reconnect tries",
                                         unit="s")
