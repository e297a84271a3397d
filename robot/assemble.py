"""Build a robot from its config: devices (real, fake, or simulated), perception, behaviour, loop.

The only module that knows every layer. Drivers are looked up by config
`type` in name -> "module:Class" tables and imported lazily, so a robot
with a Kobuki never imports pymavlink. `fake: true` on a real device keeps
the real driver and puts its byte-level fake firmware on the other end of a
pseudo-terminal in the simulated world.
"""

from __future__ import annotations

import importlib
import inspect
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from core.clock import Clock, RealClock, SimClock
from core.errors import ConfigError, RobotError
from drivers.interfaces import Device, DriveBase, FrameSource, PanTilt
from drivers.pty_pair import PtyPair
from core.types import DriveLimits, Intrinsics, PanTiltLimits
from robot.config import RobotConfig
from robot.extras import missing_extra
from robot.loop import Loop, LoopLimits
from robot.sim import SimRunner, WallClock

log = logging.getLogger(__name__)

# config type -> driver class ("module:Class"), imported only when used
BASE_DRIVERS = {
    "p2os": "drivers.p2os.driver:P2OS",
    "kobuki": "drivers.kobuki.driver:KobukiBase",
    "mavlink-pwm": "drivers.mavlink_pwm.driver:MavlinkPwmBase",
}
PANTILT_DRIVERS = {
    "visca": "drivers.visca.driver:ViscaPanTilt",
}
CAMERA_DRIVERS = {
    "opencv": "drivers.camera.opencv_source:OpenCVCamera",
    "realsense": "drivers.camera.realsense:RealSenseCamera",
}
# config type -> byte-level fake firmware factory make_fake(world, config)
FAKE_FIRMWARE = {
    "p2os": "fakes.p2os.firmware:make_fake",
    "kobuki": "fakes.kobuki.firmware:make_fake",
    "mavlink-pwm": "fakes.mavlink_pwm.firmware:make_fake",
    "visca": "fakes.visca.firmware:make_fake",
}


def import_object(ref: str, key: str = "") -> Any:
    """`module:Name`, imported now; a missing optional library is one message naming `key` and the extra.

    `key` is the config setting that chose the module (`base.type: mavlink-pwm`),
    so the message says what asked for the library and how to get it.
    """
    module, _, name = ref.partition(":")
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as exc:
        message = missing_extra(key or ref, exc)
        if message:
            raise RobotError(message) from None
        raise RobotError(f"cannot load {ref} ({exc}); is the package installed with its extras?") from exc
    except AttributeError as exc:
        raise RobotError(f"cannot load {ref} ({exc})") from exc


@dataclass
class Robot:
    """An assembled robot: open devices in order, close them in reverse with the base stopped first."""

    config: RobotConfig
    clock: Clock
    base: DriveBase
    camera: FrameSource
    pantilt: PanTilt | None
    perception: Any
    behaviour: Any
    world: Any = None
    runner: SimRunner | None = None
    devices: list[Device] = field(default_factory=list)
    speaker: Any = None
    _opened: list[Device] = field(default_factory=list)

    def open(self) -> None:
        for dev in self.devices:
            dev.open()
            self._opened.append(dev)
        if hasattr(self.behaviour, "set_drive_limits"):  # a base's limits may come from its handshake (P2OS)
            self.behaviour.set_drive_limits(self.base.limits)

    def stop_motion(self) -> None:
        for dev in (self.base, self.pantilt):
            if dev is None or dev not in self._opened:
                continue
            try:
                dev.stop()
                log.info("%s: stopped", dev.name)
            except Exception as exc:
                log.error("%s: stop failed (%s)", dev.name, exc)

    def close(self) -> None:
        self.stop_motion()
        for dev in reversed(self._opened):
            try:
                dev.close()
            except Exception as exc:
                log.error("%s: close failed (%s)", dev.name, exc)
        self._opened.clear()
        if self.runner is not None:
            self.runner.close()

    def make_loop(self, observers: list[Callable] | None = None) -> Loop:
        lc = self.config.loop
        limits = LoopLimits(1.0 / lc.rate, lc.camera_timeout, lc.base_timeout, lc.startup_grace, lc.overrun_limit)
        link = getattr(self.behaviour, "link", None)
        if link is not None:  # what the robot said to the camera network in a tick goes out after it
            observers = list(observers or []) + [link.flush]
        # the robot's clock times the freshness checks: in lockstep simulation a slow tick costs no world time
        return Loop(self.camera, self.base, self.perception, self.behaviour, limits, self.pantilt, observers,
                    speaker=self.speaker, clock=self.clock.now)

    def __enter__(self) -> "Robot":
        self.open()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _drive_limits(cfg: Any) -> DriveLimits:
    return DriveLimits(cfg.max_v, cfg.max_w, cfg.max_accel, cfg.max_angular_accel, cfg.wheel_base)


def build_world(cfg: RobotConfig, world_file: str | Path | None, seed: int | None):
    """The simulated world for this config (world file from the command line or the config)."""
    from fakes.kinematics import CameraHead, DiffDriveBody
    from fakes.world import World
    from fakes.world_file import load_world

    spec = load_world(cfg.world_path(world_file))
    body = DiffDriveBody()
    if cfg.base.type == "sim":
        b = cfg.base
        body = DiffDriveBody(wheel_base=b.wheel_base, radius=b.radius, max_v=b.max_v, max_w=b.max_w,
                             max_accel=b.max_accel, max_angular_accel=b.max_angular_accel)
    elif cfg.base.type == "mavlink-pwm":
        # the board mixes wheel speeds; the simulated body has the track of the robot the config describes,
        # so a turn rate the driver asks for is the one the body turns at (as tests/drivers' rig does)
        body = DiffDriveBody(wheel_base=cfg.base.wheel_base)
    m = cfg.camera_mount
    head = CameraHead(height=m.height, forward=m.forward, tilt=math.radians(m.tilt_deg))
    return World(spec, seed=cfg.sim.seed if seed is None else seed, body=body, head=head), spec


def build_robot(cfg: RobotConfig, world_file: str | Path | None = None, seed: int | None = None) -> Robot:
    """Assemble (but do not open) the robot. Simulated when any device is simulated or fake."""
    if cfg.simulated:
        # Mixed real and simulated devices run in real time: a real driver's timeouts must mean seconds.
        clock: Clock = WallClock() if cfg.hardware else SimClock()
        world, spec = build_world(cfg, world_file, seed)
        runner = SimRunner(clock, world, cfg.sim.step)
    else:
        clock, world, runner, spec = RealClock(), None, None, None
    devices: list[Device] = []
    camera = _build_camera(cfg, clock, world, runner)
    base = _build_base(cfg, clock, world, runner)
    pantilt = _build_pantilt(cfg, clock, world, runner)
    if pantilt is not None and not (cfg.camera.type == "sim" or getattr(cfg.camera, "fake", False)):
        from drivers.camera.head_stamp import HeadStampedCamera
        camera = HeadStampedCamera(camera, pantilt)  # a rendered camera already sees the head's true pose
    if runner is not None and "base" in cfg.hardware:
        # a real base under a rendered camera: the simulated body follows the base's odometry, first in
        # each step so the frame is rendered from where the base is now
        from robot.sim import BodyFromOdometry
        runner.devices.insert(0, BodyFromOdometry(world, base))
    devices += [d for d in (base, pantilt, camera) if d is not None]
    perception = build_perception(cfg, camera.intrinsics)
    link = None
    if cfg.behaviour.type == "navigate":
        from robot.network_link import NetworkLink
        link = NetworkLink(cfg)  # opened after the devices, closed before them
    behaviour = build_behaviour(cfg, pantilt.limits if pantilt is not None else None, base.limits, link)
    speaker = _build_speaker(cfg, base, simulated=runner is not None)
    if speaker is not None and speaker is not base:
        devices.append(speaker)
    if link is not None:
        devices.append(link)
    robot = Robot(cfg, clock, base, camera, pantilt, perception, behaviour, world, runner, devices, speaker)
    robot.world_spec = spec  # type: ignore[attr-defined]
    return robot


def _build_speaker(cfg: RobotConfig, base: DriveBase, simulated: bool) -> Any:
    from drivers.interfaces import Speaker
    from drivers.speech import EspeakSpeaker, LogSpeaker

    kind = cfg.speaker.type
    if kind == "none":
        return None
    if kind == "base" or (kind == "auto" and isinstance(base, Speaker)):
        if not isinstance(base, Speaker):
            raise ConfigError(f"speaker.type: base, but the {cfg.base.type} base has no sounds; "
                              "expected auto, espeak, log or none")
        return base
    if kind == "espeak" or (kind == "auto" and not simulated and EspeakSpeaker.available()):
        return EspeakSpeaker(cfg.speaker.voice, cfg.speaker.words_per_minute)
    return LogSpeaker()


def build_perception(cfg: RobotConfig, intrinsics: Intrinsics) -> Any:
    p = cfg.perception
    if p.type == "tracking":
        from vision.pipeline import Pipeline
        m = cfg.camera_mount  # for perception.target.height: where the lens is above the floor
        return Pipeline(p, intrinsics, lens_height=m.height, mount_tilt=math.radians(m.tilt_deg))
    raise ConfigError(f"perception.type: {p.type!r} has no builder")


def build_behaviour(cfg: RobotConfig, head_limits: PanTiltLimits | None = None,
                    drive_limits: DriveLimits | None = None, link: Any = None) -> Any:
    b = cfg.behaviour
    if b.type == "follow":
        from behaviours.follow import FollowBehaviour
        return FollowBehaviour(b, cfg.loop.rate, head_limits, drive_limits)
    if b.type == "navigate":
        from robot.network_link import NetworkLink, NetworkNavigate
        return NetworkNavigate(cfg, link if link is not None else NetworkLink(cfg))
    raise ConfigError(f"behaviour.type: {b.type!r} has no builder")


def _byte_fake(kind: str, dev_cfg: Any, clock: Clock, world: Any, runner: SimRunner, table: dict[str, str],
               baud: int | None = None) -> Any:
    """The real driver, talking over a pseudo-terminal to its fake firmware in the world."""
    from drivers.runner import lockstep
    from fakes.runner import LockstepLink

    key = f"{kind}.type: {dev_cfg.type}"
    driver_cls = import_object(table[dev_cfg.type], key)
    make_fake = import_object(FAKE_FIRMWARE[dev_cfg.type], f"{key} with fake: true")
    pair = PtyPair()
    link = LockstepLink(make_fake(world, dev_cfg), pair)
    runner.add_link(link, pair, device=kind)
    port = pair.open_driver_port(baudrate=baud or getattr(dev_cfg, "baud", 9600))
    name = f"{kind} ({dev_cfg.type}, fake)"
    if "runner" in inspect.signature(driver_cls).parameters:  # drivers built on drivers.runner get a factory
        drv = driver_cls(dev_cfg, clock, port=port, runner=lockstep(runner.pump), name=name)
    else:  # the ones not moved to a session yet still wait through pump()
        drv = driver_cls(dev_cfg, clock, port=port, pump=runner.pump, name=name)
    runner.add_device(drv)
    return drv


def _build_base(cfg: RobotConfig, clock: Clock, world: Any, runner: SimRunner | None) -> DriveBase:
    b = cfg.base
    if b.type == "sim":
        from fakes.sim_devices import SimBase
        ranges = [(math.radians(r.angle_deg), r.x, r.y, r.max_range) for r in b.ranges]
        dev = SimBase(world, clock, _drive_limits(b), ranges=ranges, name="base (sim)")
        runner.add_device(dev)
        return dev
    if getattr(b, "fake", False):
        return _byte_fake("base", b, clock, world, runner, BASE_DRIVERS)
    return import_object(BASE_DRIVERS[b.type], f"base.type: {b.type}")(b, clock)


def _build_camera(cfg: RobotConfig, clock: Clock, world: Any, runner: SimRunner | None) -> FrameSource:
    c = cfg.camera
    if c.type == "sim" or getattr(c, "fake", False):
        from fakes.sim_devices import SimCamera
        depth = getattr(c, "depth", False)
        dev = SimCamera(world, clock, c.width, c.height, math.radians(c.hfov_deg), c.fps, depth=depth,
                        name=f"camera ({c.type}{', fake' if c.type != 'sim' else ''})")
        runner.add_device(dev)
        return dev
    return import_object(CAMERA_DRIVERS[c.type], f"camera.type: {c.type}")(c, clock)


def _build_pantilt(cfg: RobotConfig, clock: Clock, world: Any, runner: SimRunner | None) -> PanTilt | None:
    p = cfg.pantilt
    if p.type == "none":
        return None
    if p.type == "sim":
        from fakes.sim_devices import SimPanTilt
        lim = PanTiltLimits(-math.radians(p.pan_range_deg), math.radians(p.pan_range_deg),
                            -math.radians(p.tilt_range_deg), math.radians(p.tilt_range_deg),
                            math.radians(p.max_rate_deg), math.radians(p.max_rate_deg))
        dev = SimPanTilt(world, clock, lim, name="pantilt (sim)")
        runner.add_device(dev)
        return dev
    if getattr(p, "fake", False):
        return _byte_fake("pantilt", p, clock, world, runner, PANTILT_DRIVERS)
    return import_object(PANTILT_DRIVERS[p.type], f"pantilt.type: {p.type}")(p, clock)
