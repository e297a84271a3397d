"""Config section of a Sony VISCA pan-tilt-zoom camera (`pantilt:` in a platform file)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from core.schema import spec

MODEL_NAMES = ("EVI-D30", "EVI-D70", "EVI-D100")


@dataclass(frozen=True)
class ViscaConfig:
    """A Sony EVI-D30/D70/D100 (or any VISCA head) on RS-232, raw VISCA over TCP, or VISCA over IP."""

    type: Literal["visca"] = "visca"
    port: str = spec("/dev/ttyUSB0", doc="serial device (RS-232, 8N1), socket://host:5678 for raw VISCA over "
                                         "TCP (PTZOptics-style), or udp://host:52381 for Sony VISCA over IP")
    model: Literal["EVI-D30", "EVI-D31", "EVI-D70", "EVI-D100"] = spec(
        "EVI-D100", doc="camera model: sets ranges, units per degree, speed and zoom tables")
    baud: int = spec(9600, ge=1200, le=115200, doc="serial speed; EVI cameras use 9600 (a D70 may be set to "
                                                   "38400)", unit="baud")
    address: int = spec(1, ge=1, le=7, doc="which camera on the daisy chain (1 = nearest the computer); "
                                           "always 1 over IP")
    ack_timeout: float = spec(0.5, gt=0.0, le=10.0, doc="how long to wait for an ACK or an inquiry answer "
                                                        "before retransmitting", unit="s")
    retries: int = spec(3, ge=0, le=20, doc="retransmissions after a timeout, and retries after 'buffer full' "
                                            "or 'not executable', before giving up")
    open_timeout: float = spec(2.0, gt=0.0, le=60.0, doc="how long open() waits for each handshake answer",
                               unit="s")
    poll_interval: float = spec(0.1, gt=0.0, le=5.0, doc="how often the pan/tilt position is asked for "
                                                         "(its age is the age of position())", unit="s")
    zoom_poll_interval: float = spec(0.5, gt=0.0, le=10.0, doc="how often the zoom position is asked for",
                                     unit="s")
    completion_timeout: float = spec(30.0, gt=0.0, le=600.0, doc="a move whose completion has not come by "
                                                                 "then is cancelled and its socket freed", unit="s")
    max_speed: float = spec(1.0, gt=0.0, le=1.0, doc="cap on move speeds as a fraction of the model's top "
                                                     "speed (a slower head shakes the image less)")
    fake: bool = spec(False, doc="run the real driver against the byte-level fake over a pseudo-terminal in "
                                 "the simulated world")

    def __post_init__(self) -> None:
        port = self.port.strip()
        if not port:
            raise ValueError("port: empty, expected a serial device (/dev/ttyUSB0), socket://HOST:PORT or "
                             "udp://HOST:52381")
        if port.startswith(("udp://", "socket://")):
            rest = port.split("://", 1)[1]
            host, _, num = rest.rpartition(":")
            if not host or not num.isdigit() or not 0 < int(num) < 65536:
                scheme = port.split("://", 1)[0]
                raise ValueError(f"port: {port!r} needs a host and a port number, e.g. {scheme}://192.168.0.100:"
                                 f"{52381 if scheme == 'udp' else 5678}")
            if port.startswith("udp://") and self.address != 1:
                raise ValueError("address: VISCA over IP always uses camera address 1")
