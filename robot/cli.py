"""The `robot` command: run, scenarios, check, init, fake, track, colours, states, tune, drive, replay, snapshot, plot, teleop, network, overhead.

Every command takes --set path.to.key=value (repeatable, validated like the
file), --log-level and --log-file. Errors a user can fix (a bad config, a
missing port, a missing extra) are printed as one clear message, without a
traceback, and exit with status 2.

Start-up is kept short (docs/readme/cli.md): this module imports no numpy,
OpenCV, pymavlink or fakes, and each subcommand's options are declared only
when that subcommand is chosen, so `robot --help` and `robot fake visca
--help` answer in well under 0.3 s.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import logging
import os
import signal
import sys
import threading
from functools import partial
from typing import Any, Callable, Sequence

from core.errors import ConfigError, RobotError
from robot.cli_args import bound_numbers, check_outputs
from robot.extras import needs_extra

log = logging.getLogger("robot")

DISTRIBUTION = "robot-follow"  # pyproject's project.name, for --version

# `robot fake NAME`: module providing add_arguments(parser) and make_server(args)
FAKE_SERVERS = {
    "p2os": "fakes.p2os.serve",
    "kobuki": "fakes.kobuki.serve",
    "visca": "fakes.visca.serve",
    "mavlink-pwm": "fakes.mavlink_pwm.serve",
}


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH.TO.KEY=VALUE",
                   help="override a config key (repeatable), validated like the file")
    p.add_argument("--log-level", default="WARNING",
                   help="DEBUG, INFO, WARNING (default), ERROR; WIRE shows every byte on every port")
    p.add_argument("--log-file", default=None, help="write the log here instead of standard error")


class _Subcommands(argparse._SubParsersAction):
    """Subcommands whose options are declared only when that subcommand is chosen.

    Declaring `robot fake visca`'s options means importing its fake, and
    `robot track`'s used to import OpenCV: doing that for every subcommand on
    every start made `robot --help` take seconds. Each subcommand parser
    carries its declaration as `_pending` until it is needed.
    """

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        chosen = self._name_parser_map.get(values[0])
        if chosen is not None:
            complete(chosen)
        super().__call__(parser, namespace, values, option_string)


class RobotParser(argparse.ArgumentParser):
    """An ArgumentParser whose subparsers are `_Subcommands` (subparsers of subparsers too)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register("action", "parsers", _Subcommands)


def complete(parser: argparse.ArgumentParser) -> None:
    """Declare a lazily declared subcommand's options now (once), with checked number types."""
    pending = parser.__dict__.pop("_pending", None)
    if pending is not None:
        declare, command = pending
        declare(parser)
        bound_numbers(parser, command)


def complete_all(parser: argparse.ArgumentParser) -> None:
    """Declare every subcommand's options, recursively (for documentation and its tests)."""
    complete(parser)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                complete_all(sub)


def _subcommand(sub: Any, name: str, help: str, declare: Callable[[argparse.ArgumentParser], None],
                command: str | None = None) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help)
    p._pending = (declare, command or name)
    return p


class _Version(argparse.Action):
    """`--version`: the installed distribution's version, looked up only when asked for."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS,
                         help="print the program's version and exit")

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        print(f"robot {package_version()}")
        parser.exit(0)


def package_version() -> str:
    """The installed distribution's version (pyproject's `version`), or a note that it is not installed."""
    from importlib import metadata

    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "(not installed: pip install -e . in the checkout)"


def _run_args(r: argparse.ArgumentParser) -> None:
    r.add_argument("config", nargs="?", default=None, help="platform config file (default configs/sim.yaml)")
    r.add_argument("--world", default=None, help="world file for the simulation (default: the config's sim.world; "
                                                 "found as sim.world is, see docs/readme/cli.md)")
    r.add_argument("--seed", type=int, default=None, help="random seed of the simulated world")
    r.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    r.add_argument("--summary-json", default=None, metavar="FILE", help="also write the summary as JSON here")
    r.add_argument("--realtime", action="store_true", default=None, help="pace the simulation to the wall clock")
    r.add_argument("--no-status", action="store_true", help="no live status line")
    r.add_argument("--record", default=None, metavar="FILE.mcap",
                   help="record every tick to an MCAP file (frames, boxes, base state, commands, states, logs)")
    r.add_argument("--record-format", default="png", choices=["png", "jpeg"],
                   help="how recorded frames are compressed: png (lossless, exact replay; default) or jpeg (smaller)")
    r.add_argument("--view", default=None, metavar="[HOST:]PORT",
                   help="serve the live operator page (127.0.0.1 unless a host is given; then a token is required)")
    _common(r)


def _scenarios_args(sc: argparse.ArgumentParser) -> None:
    sc.add_argument("config", nargs="?", default=None, help="platform config file (default configs/sim.yaml)")
    sc.add_argument("--random", type=int, required=True, metavar="N", help="how many worlds to draw")
    sc.add_argument("--seed", type=int, default=1, help="world i is drawn from seed S + i (default 1)")
    sc.add_argument("--duration", type=float, default=40.0, help="simulated seconds per world (default 40)")
    sc.add_argument("--jobs", type=int, default=2, help="worlds run at once, one process each (default 2)")
    sc.add_argument("--json", default=None, metavar="FILE", help="also write the figures and every run as JSON")
    sc.add_argument("--keep-worlds", default=None, metavar="DIR", help="write each drawn world file here")
    _common(sc)


def _check_args(c: argparse.ArgumentParser) -> None:
    c.add_argument("config", nargs="?", default=None)
    c.add_argument("--no-open", action="store_true", help="only validate the file, do not open devices")
    _common(c)


def _init_args(i: argparse.ArgumentParser) -> None:
    from robot.init import PLATFORMS

    i.add_argument("name", help="the new config: NAME.yaml is written (NAME itself if it ends in .yaml)")
    i.add_argument("--platform", required=True, choices=sorted(PLATFORMS),
                   help="the shipped config to start from: " + ", ".join(f"{k} ({v})" for k, v in PLATFORMS.items()))
    _common(i)


def _fake_args(f: argparse.ArgumentParser) -> None:
    f.set_defaults(overrides=[], log_level="WARNING", log_file=None)
    fsub = f.add_subparsers(dest="device", metavar="DEVICE")
    for name, module in FAKE_SERVERS.items():
        _subcommand(fsub, name, f"fake {name} device", partial(_fake_device_args, module), "fake")


def _fake_device_args(module: str, fp: argparse.ArgumentParser) -> None:
    try:
        importlib.import_module(module).add_arguments(fp)
    except ImportError:
        fp.set_defaults(_unavailable=module)
    _common(fp)


def _track_args(t: argparse.ArgumentParser) -> None:
    from robot.track_args import add_arguments

    add_arguments(t)
    _common(t)


def _overhead_args(ov: argparse.ArgumentParser) -> None:
    from robot.overhead_args import add_arguments

    add_arguments(ov)
    _common(ov)


def _colours_args(co: argparse.ArgumentParser) -> None:
    co.add_argument("image")
    co.add_argument("--box", required=True, help="x,y,w,h of the target in the image (pixels)")
    co.add_argument("--space", default="lab", choices=["rgb", "lab", "yuv", "hsv"])
    co.add_argument("--name", default="target")
    _common(co)


def _states_args(s: argparse.ArgumentParser) -> None:
    s.add_argument("config", nargs="?", default=None)
    s.add_argument("--format", default="text", choices=["text", "dot", "png", "svg"])
    s.add_argument("--out", default=None, help="file for dot/png/svg output")
    _common(s)


def _config_only_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None)
    _common(p)


def _drive_args(d: argparse.ArgumentParser) -> None:
    d.add_argument("config", nargs="?", default=None)
    g = d.add_mutually_exclusive_group(required=True)
    g.add_argument("--forward", type=float, metavar="METRES")
    g.add_argument("--turn", type=float, metavar="DEGREES")
    d.add_argument("--speed", type=float, default=None, help="m/s for --forward, deg/s for --turn")
    d.add_argument("--no-sensors", action="store_true",
                   help="move even when a declared obstacle sensor (ranger, sonar) has not reported")
    _common(d)


def _replay_args(rp: argparse.ArgumentParser) -> None:
    rp.add_argument("recording", help="an MCAP file written by robot run --record")
    rp.add_argument("--config", default=None, help="config to replay with (default: the one stored in the recording)")
    rp.add_argument("--summary-json", default=None, metavar="FILE", help="also write the result as JSON here")
    rp.add_argument("--view", default=None, metavar="[HOST:]PORT",
                    help="show the replay on the operator page, at the recorded pace")
    _common(rp)


def _snapshot_args(sn: argparse.ArgumentParser) -> None:
    sn.add_argument("config", nargs="?", default=None)
    sn.add_argument("--out", required=True, help="image file to write (.png, .jpg, ...)")
    sn.add_argument("--world", default=None, help="world file for a simulated camera (found as sim.world is)")
    sn.add_argument("--seed", type=int, default=None)
    sn.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for a frame (default 5)")
    _common(sn)


def _plot_args(pl: argparse.ArgumentParser) -> None:
    pl.add_argument("recording", help="an MCAP file written by robot run --record")
    pl.add_argument("--out", required=True, help="image to write (.png, .svg or .pdf)")
    _common(pl)


def _network_args(nw: argparse.ArgumentParser) -> None:
    nw.add_argument("config", help="network config (configs/network/building.yaml)")
    nw.add_argument("--camera", default=None, metavar="NAME", help="run only this camera's agent (a real deployment)")
    nw.add_argument("--duration", type=float, default=None, help="simulated seconds to run the building (default 60)")
    nw.add_argument("--request", action="append", default=[], metavar="T:CAMERA:U:V",
                    help="at simulated time T, ask for a robot at pixel (U, V) of CAMERA (repeatable)")
    nw.add_argument("--summary-json", default=None, metavar="FILE", help="write what every agent learnt here")
    nw.add_argument("--view", default=None, metavar="FILE.png",
                    help="draw the learnt neighbourhood graph and the routes over the floor plan into a PNG")
    nw.add_argument("--make-certs", default=None, metavar="DIR",
                    help="write a new CA and a certificate per camera agent (camera-NAME), robot (robot-NAME) and "
                         "the operator into DIR for zenoh-secure.json5, then exit (docs/readme/network.md)")
    nw.add_argument("--cert-host", action="append", default=[], metavar="HOST",
                    help="with --make-certs: a host name or IP the agents are reached at (repeatable; "
                         "default localhost and 127.0.0.1)")
    _common(nw)


def _teleop_args(te: argparse.ArgumentParser) -> None:
    te.add_argument("config", nargs="?", default=None)
    te.add_argument("--speed", type=float, default=None, help="forward/back speed, m/s (default 0.15)")
    te.add_argument("--turn", type=float, default=None, help="turn rate, deg/s (default 30)")
    te.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    _common(te)


# name, help, options: in the order `robot --help` lists them
COMMANDS: list[tuple[str, str, Callable[[argparse.ArgumentParser], None]]] = [
    ("run", "run a robot (default: the simulated robot in configs/sim.yaml)", _run_args),
    ("scenarios", "run the robot in N randomly drawn worlds and print the figures' spread", _scenarios_args),
    ("check", "validate a config and print it resolved; open each device and show it", _check_args),
    ("init", "write a new config from a platform's shipped one, ready to run where it is written", _init_args),
    ("fake", "serve a byte-level fake device on a pty, TCP or UDP port", _fake_args),
    ("track", "run the configured perception over recorded video, write a CSV", _track_args),
    ("overhead", "track a fleet of identical cars from an overhead camera (seed 003)", _overhead_args),
    ("colours", "learn a colour class from a box in an image and print its config block", _colours_args),
    ("states", "print the behaviour's state machine (text, dot, or png/svg with Graphviz)", _states_args),
    ("tune", "model each control loop with python-control and print its margins (extra: tune)", _config_only_args),
    ("drive", "move the base a set distance or angle by odometry, gently", _drive_args),
    ("replay", "run perception and behaviour again on a recording; report where decisions differ", _replay_args),
    ("snapshot", "save one frame from the configured camera (real or simulated)", _snapshot_args),
    ("plot", "draw distance, bearing, speed and state over time from a recording", _plot_args),
    ("teleop", "drive the base with the arrow keys (dead-man: release stops), readings shown", _teleop_args),
    ("network", "seed 004's camera network: every camera agent its own process over Zenoh (extra: network)",
     _network_args),
]


def build_parser(lazy: bool = False) -> argparse.ArgumentParser:
    """The `robot` parser; `lazy` leaves each subcommand's options undeclared until it is chosen (what main uses)."""
    ap = RobotParser(prog="robot", description="Find, centre and follow a target with a camera.")
    ap.add_argument("--version", action=_Version)
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for name, help, declare in COMMANDS:
        _subcommand(sub, name, help, declare)
    if not lazy:
        complete_all(ap)
    return ap


def setup_logging(level: str, file: str | None) -> None:
    logging.addLevelName(5, "WIRE")
    name = level.upper()
    lvl = 5 if name == "WIRE" else getattr(logging, name, None)
    if not isinstance(lvl, int):
        raise ConfigError(f"--log-level: {level!r} is not a level, expected DEBUG, INFO, WARNING, ERROR or WIRE")
    handler: logging.Handler = logging.FileHandler(file) if file else logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(lvl)
    logging.getLogger("transitions").setLevel(max(lvl, logging.WARNING))  # it logs every callback at INFO


def _sigterm(signum: int, frame: object) -> None:
    """SIGTERM behaves like Ctrl-C everywhere a command has not installed its own handler (opening included)."""
    raise KeyboardInterrupt


def _quiet_stdout() -> None:
    """After a closed pipe (`robot ... | head`), point stdout at /dev/null so the exit flush cannot raise."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Parse, run one command; every error a user can fix is one line on stderr and exit status 2."""
    ap = build_parser(lazy=True)
    try:  # argparse exits on a bad argument (status 2, its usage and one message); in-process callers get the status
        args = ap.parse_args(argv)
        if args.command is None:
            args = ap.parse_args(["run", *(argv or [])])
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 2
    old_term = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _sigterm)
    try:
        check_outputs(args)
        setup_logging(getattr(args, "log_level", "WARNING"), getattr(args, "log_file", None))
        return _dispatch(args)
    except ConfigError as exc:
        print(f"config error: {exc}", file=sys.stderr)
        return 2
    except RobotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"robot {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        hint = ("; another program holds this port, choose another one or stop it"
                if exc.errno == errno.EADDRINUSE else "")
        print(f"error:{where} {exc.strerror or exc}{hint}", file=sys.stderr)
        return 2
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _dispatch(args: argparse.Namespace) -> int:
    """Run the parsed command; each branch imports only what that command needs."""
    if args.command == "run":
        from robot.config import load_config
        from robot.run import run
        cfg = load_config(args.config, args.overrides)
        code, _ = run(cfg, args.world, args.seed, args.duration, args.summary_json, args.realtime,
                      status=False if args.no_status else None, record=args.record, view=args.view,
                      record_format=args.record_format)
        return code
    if args.command == "network":
        if args.make_certs:
            from network.launch import make_site_certs
            return make_site_certs(args.config, args.overrides, args.make_certs, args.cert_host)
        from network.launch import launch
        return launch(args.config, args.overrides, args.camera, args.duration or 60.0, args.request,
                      args.summary_json, args.view, args.log_level)
    if args.command == "scenarios":
        from robot.scenarios import scenarios
        return scenarios(args.config, args.overrides, args.random, args.seed, args.duration, args.jobs,
                         args.json, args.keep_worlds)
    if args.command == "check":
        from robot.check import check
        return check(args.config, args.overrides, open_devices=not args.no_open)
    if args.command in ("fake", "colours", "init") and args.overrides:
        raise ConfigError(f"--set {args.overrides[0]}: `robot {args.command}` reads no config file, so there is "
                          "nothing to override; use its own options (robot " + args.command + " --help)")
    if args.command == "fake":
        from robot.fake_cli import serve
        return serve(args)
    if args.command == "track":
        from robot import track
        return track.run(args)
    if args.command == "overhead":
        from robot import overhead
        return overhead.main(args)
    if args.command == "colours":
        from robot.colours import colours
        return colours(args)
    if args.command == "states":
        from robot.states import states
        return states(args.config, args.overrides, args.format, args.out)
    if args.command == "tune":
        with needs_extra("robot tune", RobotError):  # python-control is the `tune` extra
            from robot.tune import tune
        return tune(args.config, args.overrides)
    if args.command == "init":
        from robot.init import init
        return init(args.name, args.platform)
    if args.command == "drive":
        from robot.drive import drive
        return drive(args)
    if args.command == "snapshot":
        from robot.snapshot import snapshot
        return snapshot(args.config, args.overrides, args.out, args.timeout, args.world, args.seed)
    if args.command == "teleop":
        from robot.teleop import teleop
        return teleop(args.config, args.overrides, args.speed, args.turn, args.duration)
    if args.command == "plot":
        from robot.plot import plot
        return plot(args.recording, args.out)
    if args.command == "replay":
        from robot.replay import replay
        code, _ = replay(args.recording, args.config, args.overrides, args.summary_json, view=args.view)
        return code
    raise SystemExit(2)


if __name__ == "__main__":
    sys.exit(main())
