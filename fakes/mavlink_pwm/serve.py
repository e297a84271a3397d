"""`robot fake mavlink-pwm`: serve the fake board on its own, in real time, on UDP, TCP or a pty.

A ground station reaches `--udp 14550` with `udpout:127.0.0.1:14550` (the
fake answers whoever wrote last), `--tcp 5760` with `tcp:127.0.0.1:5760`,
and `--pty` with the printed /dev/pts path. The fake steps its own empty
world in real time, since no simulation runner does it here.
"""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the board is built on pymavlink: imported when served, not when `--help` lists the options
    from fakes.kinematics import WorldView
    from fakes.mavlink_pwm.firmware import FakeBoardConfig, FakeRoverBoard
    from fakes.runner import RealTimeServer


class SteppedBoard:
    """The board core plus the world it drives, stepped by the time the server hands in."""

    def __init__(self, world: WorldView, board: FakeRoverBoard) -> None:
        self.world = world
        self.board = board
        self._last: float | None = None

    def feed(self, data: bytes, now: float) -> None:
        self.board.feed(data, now)

    def poll(self, now: float) -> list[bytes]:
        if self._last is not None and now > self._last:
            self.world.step(now - self._last)
        self._last = now
        return self.board.poll(now)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--udp", type=int, metavar="PORT", help="serve on this UDP port (ground stations: 14550)")
    where.add_argument("--tcp", type=int, metavar="PORT", help="serve on this TCP port (SITL style: 5760)")
    where.add_argument("--pty", action="store_true", help="serve on a new pseudo-terminal")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this host only)")
    parser.add_argument("--sysid", type=int, default=1, help="the board's system id (MAV_SYSID)")
    parser.add_argument("--gcs-sysid", type=int, default=255, help="the only system id whose RC overrides count")
    parser.add_argument("--frame", choices=("skid", "passthrough", "servo"), default="skid",
                        help="outputs 1/3 as ArduPilot skid steering (73/74), RC passthrough, or plain servos")
    parser.add_argument("--override-timeout", type=float, default=3.0, help="RC_OVERRIDE_TIME in s")
    parser.add_argument("--stream-hz", type=float, default=0.0,
                        help="stream telemetry at this rate before anyone asks (default: wait to be asked)")
    parser.add_argument("--board-pose", action="store_true", help="also send LOCAL_POSITION_NED")
    parser.add_argument("--sonar", action="append", type=int, default=[], metavar="ORIENTATION",
                        help="add an ultrasonic DISTANCE_SENSOR with this MAV_SENSOR_ORIENTATION "
                             "(0 forward, 2 right, 4 back, 6 left); repeat for more")
    parser.add_argument("--prearm-time", type=float, default=0.0, metavar="S",
                        help="refuse arming (FAILED, then the reason as STATUSTEXT) until S s after boot, with the "
                             "pre-arm bit of SYS_STATUS unhealthy meanwhile, as a freshly booted ArduPilot does "
                             "(about 26 s); default 0")
    parser.add_argument("--signing-key-file", default="", help="file holding the MAVLink 2 signing secret")
    parser.add_argument("--signing-key-env", default="", help="environment variable holding the secret")


def board_config(args: argparse.Namespace) -> FakeBoardConfig:
    from fakes.mavlink_pwm.board_config import read_key
    from fakes.mavlink_pwm.firmware import FakeBoardConfig, FakeSensor

    if args.signing_key_env and not os.environ.get(args.signing_key_env, "").strip():
        raise SystemExit(f"--signing-key-env: environment variable {args.signing_key_env} is not set")
    key = read_key(args.signing_key_file, args.signing_key_env)
    sensors = [FakeSensor(id=i, orientation=o) for i, o in enumerate(args.sonar)]
    return FakeBoardConfig(sysid=args.sysid, gcs_sysid=args.gcs_sysid, frame=args.frame,
                           override_timeout=args.override_timeout, default_stream_hz=args.stream_hz,
                           board_pose=args.board_pose, sensors=sensors, signing_key=key,
                           prearm_time=getattr(args, "prearm_time", 0.0))


def make_server(args: argparse.Namespace) -> RealTimeServer:
    """A RealTimeServer (.address, .start(), .stop()) serving a fresh board per TCP connection."""
    from core.clock import RealClock
    from fakes.kinematics import EmptyWorld
    from fakes.mavlink_pwm.firmware import FakeRoverBoard
    from fakes.runner import RealTimeServer

    cfg = board_config(args)

    def factory() -> SteppedBoard:
        world = EmptyWorld()
        return SteppedBoard(world, FakeRoverBoard(world, cfg))

    return RealTimeServer(factory, tcp=args.tcp, udp=args.udp, pty=bool(args.pty), host=args.host,
                          clock=RealClock())
