"""`robot fake kobuki --tcp PORT | --pty`: the fake base on its own, for any Kobuki client.

Each client session (each TCP connection) gets a fresh base on an empty
floor, stepped in real time, as a real base would be power-cycled.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING
import logging

from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.kobuki.firmware import WHEEL_BASE, KobukiFakeOptions, KobukiFirmware

if TYPE_CHECKING:  # the server (ptys, sockets, pyserial) is imported when serving, not for `--help`
    from fakes.runner import RealTimeServer

log = logging.getLogger(__name__)


def _version(text: str) -> tuple[int, int, int]:
    parts = text.split(".")
    try:
        nums = tuple(int(p) for p in parts)
    except ValueError:
        nums = ()
    if len(nums) != 3 or not all(0 <= n <= 255 for n in nums):
        raise argparse.ArgumentTypeError(f"{text!r}: expected MAJOR.MINOR.PATCH, each 0..255, e.g. 1.2.0")
    return nums  # type: ignore[return-value]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--tcp", type=int, metavar="PORT", help="listen on this TCP port (client: socket://HOST:PORT)")
    where.add_argument("--udp", type=int, metavar="PORT", help="serve one UDP peer on this port (not a Kobuki "
                                                               "convention; for tools that want datagrams)")
    where.add_argument("--pty", action="store_true", help="create a pseudo-terminal and print its path")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--watchdog", type=float, default=0.5, metavar="SECONDS",
                        help="stop the wheels after this long without a base-control command; 0 = hold the last "
                             "command forever (default 0.5)")
    parser.add_argument("--firmware", type=_version, default=(1, 2, 0), metavar="X.Y.Z",
                        help="firmware version to report (default 1.2.0)")
    parser.add_argument("--battery", type=float, default=16.0, metavar="VOLTS", help="battery voltage (default 16.0)")


class _Session:
    """A fresh base on an empty floor, stepped by the real-time server's clock."""

    def __init__(self, options: KobukiFakeOptions) -> None:
        self.world = EmptyWorld(DiffDriveBody(wheel_base=WHEEL_BASE, max_v=0.7, max_w=3.2))
        self.firmware = KobukiFirmware(self.world, options)
        self._t: float | None = None

    def feed(self, data: bytes, now: float) -> None:
        self.firmware.feed(data, now)

    def poll(self, now: float) -> list[bytes]:
        if self._t is not None:
            self.world.step(now - self._t)
        self._t = now
        return self.firmware.poll(now)


def make_server(args: argparse.Namespace) -> RealTimeServer:
    """A server with .address, .start(), .stop(); the CLI prints .address and waits for Ctrl-C."""
    from fakes.runner import RealTimeServer

    options = KobukiFakeOptions(watchdog=args.watchdog or None, firmware_version=tuple(args.firmware),
                                battery_voltage=args.battery)
    server = RealTimeServer(lambda: _Session(options), tcp=args.tcp, udp=args.udp, pty=bool(args.pty),
                            host=args.host)
    log.info("fake kobuki (firmware %s) at %s", ".".join(map(str, options.firmware_version)), server.address)
    return server
