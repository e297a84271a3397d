"""`robot fake p2os --tcp 8101 | --pty`: the fake Pioneer on its own, for ARIA, MobileSim clients or our driver.

Standing alone there is no shared simulation, so each connection gets an
`EmptyWorld` that this module steps in real time before every firmware poll.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING
import logging

from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.p2os.firmware import BAUD_BY_INDEX, FakeP2OSConfig, PioneerFirmware, make_fake
from fakes.p2os.robots import ROBOT_TYPES

if TYPE_CHECKING:  # the server (ptys, sockets, pyserial) is imported when serving, not for `--help`
    from fakes.runner import RealTimeServer

log = logging.getLogger(__name__)


class SteppingCore:
    """A firmware core plus the empty world it moves, stepped on the times the server polls with."""

    def __init__(self, config: FakeP2OSConfig) -> None:
        robot = ROBOT_TYPES[config.subclass]
        # wheel base from DiffConvFactor (w = (R - L)/2 * diff => track = 2/diff mm), sheet section 6
        self.world = EmptyWorld(DiffDriveBody(wheel_base=2.0 / robot.diff / 1000.0, max_v=robot.top_mm_s / 1000.0,
                                              max_accel=2.0, max_angular_accel=8.0))
        self.core: PioneerFirmware = make_fake(self.world, config)
        self._last: float | None = None

    def feed(self, data: bytes, now: float) -> None:
        self.core.feed(data, now)

    def poll(self, now: float) -> list[bytes]:
        if self._last is not None and now > self._last:
            self.world.step(now - self._last)
        self._last = now
        return self.core.poll(now)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options for `robot fake p2os`."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--tcp", type=int, metavar="PORT", help="listen on TCP PORT (8101 is MobileSim's)")
    where.add_argument("--udp", type=int, metavar="PORT", help="serve datagrams on UDP PORT (not usual for P2OS)")
    where.add_argument("--pty", action="store_true", help="make a pseudo-terminal and print its path")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    parser.add_argument("--subclass", default="p3dx-sh", choices=sorted(ROBOT_TYPES),
                        help="robot type reported in SYNC2/CONFIG (default p3dx-sh)")
    parser.add_argument("--name", default="fake-pioneer", help="robot name reported in SYNC2")
    parser.add_argument("--baud", type=int, default=9600, choices=BAUD_BY_INDEX,
                        help="HOST port rate at power-up, reported in CONFIG (a pty carries any rate; default 9600)")
    parser.add_argument("--battery", type=float, default=12.6, help="battery voltage to report (V)")
    parser.add_argument("--watchdog", type=float, default=2.0, help="firmware watchdog (s, default 2)")
    parser.add_argument("--front-bumps", type=int, default=5, choices=range(0, 8), metavar="N",
                        help="front bumper segments reported in CONFIG (0: no ring, as the simulator's p3dx; "
                             "a collision then shows only as stall bits; default 5)")
    parser.add_argument("--rear-bumps", type=int, default=5, choices=range(0, 8), metavar="N",
                        help="rear bumper segments (default 5)")


def make_server(args: argparse.Namespace) -> RealTimeServer:
    """A real-time server for the fake; `.address` is what a client opens (socket://... or a /dev/pts path)."""
    from fakes.runner import RealTimeServer

    cfg = FakeP2OSConfig(name=args.name, subclass=args.subclass, baud=args.baud, battery=args.battery,
                         watchdog=args.watchdog, front_bumps=getattr(args, "front_bumps", 5),
                         rear_bumps=getattr(args, "rear_bumps", 5))
    tcp = getattr(args, "tcp", None)
    udp = getattr(args, "udp", None)
    pty = bool(getattr(args, "pty", False)) or (tcp is None and udp is None)
    server = RealTimeServer(lambda: SteppingCore(cfg), tcp=tcp, udp=udp, pty=pty if tcp is None and udp is None
                            else False, host=args.host)
    log.info("fake p2os (%s, %s) at %s", cfg.subclass, cfg.name, server.address)
    return server
