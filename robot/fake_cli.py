"""`robot fake DEVICE`: serve one byte-level fake until Ctrl-C, printing where it listens."""

from __future__ import annotations

import argparse
import errno
import importlib
import signal
import threading

from core.errors import RobotError


def serve(args: argparse.Namespace) -> int:
    from robot.cli import FAKE_SERVERS

    if not getattr(args, "device", None):
        raise RobotError("robot fake: name a device: " + ", ".join(FAKE_SERVERS))
    if getattr(args, "_unavailable", None):
        raise RobotError(f"robot fake {args.device}: not available in this build ({args._unavailable} is missing)")
    where = _where(args)
    try:
        server = importlib.import_module(FAKE_SERVERS[args.device]).make_server(args)
    except OSError as exc:
        raise _port_error(args.device, where, exc) from None
    except ImportError as exc:
        raise _missing_library(args.device, exc) from None
    done = threading.Event()
    old = {s: signal.signal(s, lambda *_: done.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            server.start()
        except OSError as exc:
            raise _port_error(args.device, where, exc) from None
        print(f"fake {args.device} listening on {server.address}", flush=True)
        done.wait()
    finally:
        server.stop()
        for s, h in old.items():
            signal.signal(s, h)
    return 0


def _where(args: argparse.Namespace) -> str:
    host = getattr(args, "host", "127.0.0.1")
    for kind in ("tcp", "udp"):
        port = getattr(args, kind, None)
        if port is not None:
            return f"{kind.upper()} {host}:{port}"
    return "a pty"


def _port_error(device: str, where: str, exc: OSError) -> RobotError:
    """A bind failure as one line naming the address and what to do (Address already in use, no permission)."""
    if exc.errno == errno.EADDRINUSE:
        return RobotError(f"robot fake {device}: {where} is already in use; choose another port or stop what holds it")
    if exc.errno == errno.EACCES:
        return RobotError(f"robot fake {device}: {where}: permission denied; ports below 1024 need root, choose a higher one")
    return RobotError(f"robot fake {device}: cannot listen on {where}: {exc.strerror or exc}")


def _missing_library(device: str, exc: ImportError) -> RobotError:
    """A fake built on an optional library (the MAVLink board on pymavlink) names the extra that brings it."""
    from robot.extras import missing_extra

    return RobotError(missing_extra(f"robot fake {device}", exc) or f"robot fake {device}: cannot load the fake ({exc})")
