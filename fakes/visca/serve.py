"""`robot fake visca ...`: serve the fake camera on UDP (VISCA over IP), TCP (raw VISCA) or a pty.

The camera's head lives in its own EmptyWorld; the fake moves the head
itself on the time it is given, so nothing else needs stepping. There is one
camera per fake, whatever the transport: on TCP it serves several clients
at once and keeps its position, zoom and power when a client hangs up, as a
camera on a network does (a client library that opens one connection per
command reads back what the previous one set).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from fakes.kinematics import EmptyWorld
from fakes.visca.camera import FakeOptions
from fakes.visca.firmware import make_fake
from fakes.visca.models import FAKE_MODELS

if TYPE_CHECKING:  # the server (ptys, sockets, pyserial) is imported when serving, not for `--help`
    from fakes.runner import RealTimeServer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--udp", type=int, metavar="PORT",
                       help="Sony VISCA over IP on this UDP port (cameras use 52381)")
    where.add_argument("--tcp", type=int, metavar="PORT",
                       help="raw VISCA packets on this TCP port, as PTZOptics-style cameras do (5678)")
    where.add_argument("--pty", action="store_true", help="serial VISCA on a new pseudo-terminal")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1; 0.0.0.0 exposes the fake to the network)")
    parser.add_argument("--model", default="EVI-D100", choices=sorted(FAKE_MODELS),
                        help="camera model to emulate (ranges, speeds, IDs)")
    parser.add_argument("--no-ack", action="store_true", help="fault drill: never acknowledge commands")
    parser.add_argument("--buffer-full", type=int, default=0, metavar="N",
                        help="fault drill: answer the first N commands with 'command buffer full'")


def make_server(args: argparse.Namespace) -> RealTimeServer:
    """A ready-to-start server; `.address` says where to point the driver."""
    from fakes.runner import RealTimeServer

    framing = "ip" if args.udp is not None else "serial"
    opts = FakeOptions(model=args.model, framing=framing, no_ack=getattr(args, "no_ack", False),
                       buffer_full=getattr(args, "buffer_full", 0))
    world = EmptyWorld()

    def factory():
        return make_fake(world, opts)

    return RealTimeServer(factory, tcp=args.tcp, udp=args.udp, pty=bool(args.pty), host=args.host, shared=True)
