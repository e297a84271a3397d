"""`robot fake p2os --tcp PORT`: the served fake, reached by the real driver at socket://, as MobileSim is."""

from __future__ import annotations

import argparse
import threading

import pytest

from core.clock import RealClock
from drivers.p2os.config import P2OSConfig
from drivers.p2os.driver import P2OS
from fakes.p2os.serve import add_arguments, make_server


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="robot fake p2os")
    add_arguments(parser)
    return parser.parse_args(argv)


def test_arguments_and_pty_address() -> None:
    args = parse(["--pty", "--subclass", "p3at", "--name", "bench"])
    assert args.pty and args.subclass == "p3at" and args.host == "127.0.0.1"
    server = make_server(args)
    try:
        assert server.address.startswith("/dev/pts/")
    finally:
        server.stop()
    with pytest.raises(SystemExit):
        parse(["--subclass", "roomba"])


def test_driver_over_tcp_like_mobilesim() -> None:
    server = make_server(parse(["--tcp", "0", "--name", "tcp-bot"])).start()
    try:
        assert server.address.startswith("socket://127.0.0.1:")
        drv = P2OS(P2OSConfig(port=server.address, baud=38400), RealClock())
        try:
            drv.open()
            ident = drv.identity()
            assert ident["name"] == "tcp-bot" and ident["baud"] == ""  # no baud on TCP
            wake, t0 = threading.Event(), drv.state().timestamp
            for _ in range(100):
                drv.drive(0.2, 0.0)
                if drv.state().v > 0.05:
                    break
                wake.wait(0.02)
            assert drv.state().v > 0.05 and drv.state().timestamp > t0
        finally:
            drv.close()
    finally:
        server.stop()
