"""The `base:` config section for a Pioneer (P2OS / AROS / ARCOS) base, validated by core.schema.load."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from core.schema import spec

STANDARD_BAUDS = (9600, 19200, 38400, 57600, 115200)


@dataclass(frozen=True)
class P2OSConfig:
    """How to reach and drive a Pioneer 2/3 (or MobileSim/AMRISim at socket://127.0.0.1:8101)."""

    type: Literal["p2os"] = "p2os"
    port: str = spec("/dev/ttyUSB0", doc="serial device, or socket://host:8101 for MobileSim/AMRISim or "
                                         "`robot fake p2os --tcp 8101`")
    baud: int = spec(9600, doc="first baud rate to try (9600 is the controller's default); the other "
                               "standard rates are tried if the robot does not answer")
    baud_fallback: bool = spec(True, doc="try 9600, 38400, 19200, 115200, 57600 if the configured rate gets "
                                         "no answer (serial ports only)")
    model: str = spec("", doc="force the parameter set (p2dx, p2de, p2d8, p3dx, p3dx-sh, p2at, p3at, p3at-sh); "
                              "empty: chosen from the subclass the robot reports")
    drive_command: Literal["vel", "vel2"] = spec("vel", doc="vel: VEL + RVEL (ARIA's way); vel2: wheel speeds "
                                                            "with VEL2 (Player's way, 20 mm/s steps)")
    max_speed: float = spec(0.5, gt=0.0, le=2.2, doc="forward speed cap, further capped by the model and the "
                                                     "robot's CONFIG", unit="m/s")
    max_turn_rate: float = spec(math.radians(100.0), gt=0.0, le=math.radians(500.0),
                                doc="turn rate cap", unit="rad/s")
    accel: float = spec(0.0, ge=0.0, le=5.0, doc="translational acceleration sent with SETA (0: keep the "
                                                 "robot's FLASH value)", unit="m/s^2")
    angular_accel: float = spec(0.0, ge=0.0, le=20.0, doc="rotational acceleration sent with SETRA (0: keep "
                                                         "the robot's FLASH value)", unit="rad/s^2")
    sonar: bool = spec(True, doc="turn the sonar ring on (SONAR 1) or off (SONAR 0)")
    encoders: bool = spec(False, doc="ask for the ENCODER packet stream (raw wheel counts in state.extra)")
    request_config: bool = spec(True, doc="ask for the CONFIG packet at connect (firmware version, limits, "
                                          "watchdog, bumper counts)")
    reset_odometry: bool = spec(False, doc="send SETO at connect so the firmware's own odometry restarts at 0")
    pulse_interval: float = spec(0.5, gt=0.0, le=1.5, doc="longest gap between commands; a PULSE fills it so "
                                                          "the firmware watchdog (2 s) never fires", unit="s")
    command_timeout: float = spec(1.0, ge=0.0, le=60.0, doc="stop the base when drive() has not been called "
                                                            "for this long (a hung control loop must not leave "
                                                            "it driving; 0: never)", unit="s")
    sync_timeout: float = spec(0.5, gt=0.0, le=5.0, doc="wait for each handshake reply", unit="s")
    sync_tries: int = spec(3, ge=1, le=20, doc="SYNC0 attempts per baud rate before trying the next")
    config_timeout: float = spec(1.0, ge=0.0, le=5.0, doc="wait for the CONFIG reply (continues without it)",
                                 unit="s")
    stale_after: float = spec(0.5, gt=0.0, le=10.0, doc="no SIP for this long: log it and stop the motors "
                                                        "(SIPs come every 100 ms)", unit="s")
    lost_after: float = spec(3.0, gt=0.0, le=60.0, doc="no SIP for this long: the base counts as lost; "
                                                       "drive() raises, or a reconnect starts", unit="s")
    reconnect: bool = spec(False, doc="re-open and re-handshake a lost base, with back-off")
    reconnect_backoff: float = spec(1.0, gt=0.0, le=60.0, doc="first wait before a reconnect; doubles each "
                                                              "failure", unit="s")
    reconnect_backoff_max: float = spec(10.0, gt=0.0, le=600.0, doc="longest wait between reconnects", unit="s")
    fake: bool = spec(False, doc="run the real driver against the byte-level fake over a pseudo-terminal in "
                                 "the simulated world")

    def __post_init__(self) -> None:
        if self.baud not in STANDARD_BAUDS:
            raise ValueError(f"baud: {self.baud} is not a P2OS rate, expected one of "
                             + ", ".join(str(b) for b in STANDARD_BAUDS))
        if not self.port or not self.port.strip():
            raise ValueError("port: empty, expected a serial device (/dev/ttyUSB0) or socket://host:8101")
        if self.model:
            from drivers.p2os.models import MODELS
            if self.model.lower() not in MODELS:
                raise ValueError(f"model: {self.model!r} is not a known Pioneer, expected one of "
                                 + ", ".join(sorted(MODELS)) + " (or empty to use what the robot reports)")
        if self.lost_after <= self.stale_after:
            raise ValueError(f"lost_after: {self.lost_after} s must be longer than stale_after "
                             f"({self.stale_after} s)")
