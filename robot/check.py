"""`robot check CONFIG`: validate and print the resolved config; then open each device, say who it is, read it once.

The first command on a new robot, before anything moves: it proves each
cable, port and baud rate, shows what the firmware says it is (a P2OS
robot's name, class and subclass; a Kobuki's hardware and firmware versions
and unique id; a VISCA head's model and ROM; a MAVLink board's autopilot
and vehicle type) and one reading of every sensor. It never commands motion:
devices are opened, waited on until they have reported (or a timeout), read
and closed (closing sends the usual stop, which moves nothing). A board that
arms (MAVLink) is opened without arming it or changing its mode, and is not
disarmed at close: `check` leaves it as it found it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
import sys
from typing import Any, TextIO

import yaml

from core.schema import dump
from core.types import BaseState
from robot.assemble import Robot, build_robot
from robot.config import load_config
from robot.drive import bumper_name
from robot.sensors import silent_sensors
from robot.sim import wait_on

log = logging.getLogger(__name__)

REPORT_TIMEOUT = 3.0  # s on the robot's clock: how long to wait for the first report of every device
SETTLE = 0.3  # s after the first reports, so every stream (sonar ring, head position) has come round once

# labels for identity fields that are not self-explanatory
_LABELS = {"name": "robot name", "serial": "serial number", "unique_id": "unique id", "model_id": "model id",
           "parameters": "parameter set", "rom": "ROM version"}


def check(path: str | None, overrides: list[str], open_devices: bool = True, out: TextIO | None = None) -> int:
    """Validate, print the resolved config, then (unless `open_devices` is False) open, identify and read each device.

    Returns the exit status: 0 when every device answered, 1 when one opened
    but never reported. A device that cannot be opened raises its RobotError
    (the CLI prints it and exits 2).
    """
    out = out or sys.stdout
    cfg = load_config(path, overrides)
    world = None
    if cfg.simulated:  # a world that cannot be found or read makes the config unusable in simulation
        from fakes.world_file import load_world

        world = cfg.world_path()
        load_world(world)
    data = dump(cfg)
    data.pop("source", None)
    print(f"# {cfg.source}: valid", file=out)
    if world is not None:
        print(f"# world (sim.world): {world}", file=out)
    print(yaml.safe_dump(data, sort_keys=False).rstrip(), file=out)
    if not open_devices:
        return 0
    robot = build_robot(hands_off(cfg))
    try:
        robot.open()
        return check_robot(robot, out)
    finally:
        robot.close()


# Config keys of a base that make open() command the device (arm it, change its mode, disarm it at close),
# and the values that leave it alone.
_HANDS_OFF = {"arm": False, "mode": None, "disarm_on_close": False}


def hands_off(cfg: Any) -> Any:
    """The config with every base setting that would command the device at open or close switched off."""
    base = cfg.base
    if not dataclasses.is_dataclass(base):
        return cfg
    names = {f.name for f in dataclasses.fields(base)}
    changes = {k: v for k, v in _HANDS_OFF.items() if k in names and getattr(base, k) != v}
    if not changes:
        return cfg
    log.info("check: opening the base without %s", ", ".join(sorted(changes)))
    return dataclasses.replace(cfg, base=dataclasses.replace(base, **changes))


def check_robot(robot: Robot, out: TextIO) -> int:
    """Identify and read each device of an opened robot, moving nothing; 0 if every device reported, else 1."""
    clock, runner, base, camera, pantilt = robot.clock, robot.runner, robot.base, robot.camera, robot.pantilt
    t_open = clock.now()

    def reported() -> bool:
        return base.state().timestamp >= t_open and camera.latest() is not None

    ok = wait_on(clock, runner, REPORT_TIMEOUT, reported)
    wait_on(clock, runner, SETTLE)
    mode = "simulated in lockstep" if runner is not None and not runner.realtime else \
        "real time, with simulated devices" if runner is not None else "real time"
    print(f"\n# devices ({mode}); nothing is moved", file=out)
    for role, dev in (("base", base), ("pantilt", pantilt), ("camera", camera)):
        if dev is not None:
            _identity(role, dev, out)
    print("\n# one reading of each sensor", file=out)
    st = base.state()
    fresh = st.timestamp >= t_open
    silent = silent_sensors(robot.config.base, st) if fresh else []
    _base_reading(st, fresh, out, silent)
    if pantilt is not None:
        p = pantilt.position()
        print(f"head: pan {math.degrees(p.pan):+.1f} deg, tilt {math.degrees(p.tilt):+.1f} deg, zoom {p.zoom:.2f}"
              f"{', moving' if p.moving else ''}", file=out)
    f = camera.latest()
    if f is not None:
        depth = ""
        if f.depth is not None:
            c = f.depth[f.height // 2, f.width // 2]
            depth = f", depth {f.depth.shape[1]}x{f.depth.shape[0]} (centre {c:.2f} m)" if math.isfinite(c) and c > 0 \
                else f", depth {f.depth.shape[1]}x{f.depth.shape[0]} (centre unknown)"
        print(f"camera: frame {f.width}x{f.height}{depth}, frame #{f.seq}", file=out)
    else:
        print(f"camera: NO FRAME within {REPORT_TIMEOUT:.0f} s (is the camera plugged in and free? "
              "is `camera.source` right?)", file=out)
    if not ok:
        print("\nnot every device reported in time: see above", file=out)
        return 1
    if silent:
        print(f"\n{len(silent)} declared sensor(s) never reported: see above", file=out)
        return 1
    return 0


def _identity(role: str, dev: Any, out: TextIO) -> None:
    """Who the device says it is: the driver's identity() where it has one, else its DeviceInfo."""
    info = dev.info
    port = f" on {info.port}" if info.port else ""
    name = dev.name if dev.name.startswith(role) else f"{role} ({dev.name})"
    print(f"\n{name}{port}", file=out)
    lines: dict[str, Any] = {}
    ident = dev.identity() if callable(getattr(dev, "identity", None)) else {}
    if ident:
        lines.update(ident)
    else:
        lines["model"] = info.model
        if info.firmware:
            lines["firmware"] = info.firmware
        if info.serial:
            lines["serial"] = info.serial
    if info.kind == "mavlink-pwm":
        lines.update(_mavlink_names(info.model))
    for k, v in dict(info.details).items():
        lines.setdefault(k, v)
    for k, v in lines.items():
        if v in ("", None):
            continue
        print(f"  {_LABELS.get(k, k.replace('_', ' '))}: {_fmt(v)}", file=out)
    said, used = str(lines.get("subclass", "")).lower(), str(lines.get("parameters", "")).lower()
    if said and used and said != used:  # P2OS: a forced parameter set that is not the robot's scales odometry wrongly
        print(f"  WARNING: the robot says it is a {said} but base.model forces the {used} parameters; distances "
              f"and turns will be scaled wrongly unless that is intended (set base.model: {said}, or \"\" to follow "
              "the robot)", file=out)


def _mavlink_names(model: str) -> dict[str, str]:
    """The heartbeat's MAV_TYPE / MAV_AUTOPILOT numbers by their names in the MAVLink common dialect."""
    m = re.search(r"MAV_TYPE (\d+) / MAV_AUTOPILOT (\d+)", model)
    if not m:
        return {}
    kind, pilot = int(m.group(1)), int(m.group(2))
    try:
        from pymavlink.dialects.v20 import common as mav
        kind_name = mav.enums["MAV_TYPE"][kind].name if kind in mav.enums["MAV_TYPE"] else "unknown"
        pilot_name = mav.enums["MAV_AUTOPILOT"][pilot].name if pilot in mav.enums["MAV_AUTOPILOT"] else "unknown"
    except ImportError:  # the names are a nicety; the numbers are what the board sent
        kind_name = pilot_name = "?"
    return {"autopilot": f"{pilot_name} ({pilot})", "type": f"{kind_name} ({kind})"}


def _flags(values: tuple[bool, ...], bumpers: bool = False) -> str:
    if not values:
        return "none fitted"
    pressed = [bumper_name(i, len(values)) if bumpers else str(i) for i, v in enumerate(values) if v]
    return f"{len(values)}, " + (f"ACTIVE: {' '.join(pressed)}" if pressed else "all clear")


def _base_reading(st: BaseState, fresh: bool, out: TextIO, silent: list[str]) -> None:
    """The base's one reading; `silent` names the declared obstacle sensors that sent nothing.

    They are listed under the ranges line, which never says "none fitted" for
    rangers the config declares (that read as if nothing were missing).
    """
    if not fresh:
        print("base: NO REPORT since it was opened (check the cable and that the base is switched on)", file=out)
    p = st.pose
    print(f"base pose ({st.pose_source}): x {p.x:+.3f} m, y {p.y:+.3f} m, theta {math.degrees(p.theta):+.1f} deg",
          file=out)
    if st.battery_voltage is not None:
        frac = "" if st.battery_fraction is None else f" ({100 * st.battery_fraction:.0f} %)"
        print(f"battery: {st.battery_voltage:.1f} V{frac}", file=out)
    else:
        print("battery: not reported", file=out)
    print(f"motors: {'enabled' if st.motors_enabled else 'DISABLED (motor switch or e-stop?)'}", file=out)
    print(f"bumpers: {_flags(st.bumpers, bumpers=True)}", file=out)
    print(f"cliffs: {_flags(st.cliffs)}", file=out)
    print(f"wheel drops: {_flags(st.wheel_drops)}", file=out)
    if st.stalled:
        print(f"stall: {_flags(st.stalled)}", file=out)
    if not st.ranges:
        print(f"ranges: {len(silent)} declared, none reporting:" if silent else "ranges: none fitted", file=out)
    else:
        print(f"ranges ({len(st.ranges)}):", file=out)
    for i, r in enumerate(st.ranges):
        d = f"{r.distance:.3f} m" if r.distance is not None else f"no echo (beyond {r.max_range:.1f} m)"
        print(f"  {i:2d} at {math.degrees(r.angle):+6.1f} deg: {d}", file=out)
    for name in silent:
        print(f"  NOT REPORTING: {name} is declared but sent no reading (is it wired and powered? "
              "or remove it from the config)", file=out)


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
