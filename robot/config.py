"""The robot config: one YAML file per platform, parsed once into typed, validated objects.

Every device section names its driver by `type`; every real device can be
switched to its fake with `fake: true`. Precedence: file < --set on the
command line. The world file named in a config (or by --world) is found
next to the config first (core/paths.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Union

from behaviours.follow_config import FollowConfig
from behaviours.navigate import NavigateConfig
from drivers.camera.config import OpenCVCameraConfig, RealSenseConfig
from drivers.kobuki.config import KobukiConfig
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.p2os.config import P2OSConfig
from drivers.visca.config import ViscaConfig
from core.errors import ConfigError
from core.schema import apply_overrides, load, read_yaml, spec
from core.paths import resolve_world, shipped
from vision.config import PerceptionConfig

DEFAULT_CONFIG = "configs/sim.yaml"


@dataclass
class RangeMount:
    """Where one sonar/ultrasonic sensor sits: pointing angle (deg, 0 ahead, + left), position (m)."""

    angle_deg: float = spec(0.0, ge=-180.0, le=180.0, unit="deg", doc="pointing direction, 0 ahead, + left")
    x: float = spec(0.0, ge=-2.0, le=2.0, unit="m", doc="position ahead of the body centre")
    y: float = spec(0.0, ge=-2.0, le=2.0, unit="m", doc="position left of the body centre")
    max_range: float = spec(3.0, gt=0.0, le=20.0, unit="m", doc="no echo beyond this")


@dataclass
class SimBaseConfig:
    """An interface-level simulated differential-drive base (no bytes)."""

    type: Literal["sim"]
    max_v: float = spec(0.6, gt=0.0, le=3.0, unit="m/s", doc="top forward speed; drive() clips to it")
    max_w: float = spec(2.0, gt=0.0, le=10.0, unit="rad/s", doc="top turn rate")
    max_accel: float = spec(0.8, gt=0.0, le=10.0, unit="m/s^2", doc="the body slews to a new speed at most this fast")
    max_angular_accel: float = spec(3.0, gt=0.0, le=30.0, unit="rad/s^2", doc="the same for the turn rate")
    wheel_base: float = spec(0.33, gt=0.05, le=2.0, unit="m", doc="distance between the wheels")
    radius: float = spec(0.2, gt=0.05, le=2.0, unit="m", doc="body radius, for collisions")
    ranges: list[RangeMount] = spec(default_factory=list, doc="sonar/ultrasonic sensors, read from the world by ray casting")


@dataclass
class SimCameraConfig:
    """A camera rendered from the simulated world."""

    type: Literal["sim"]
    width: int = spec(320, ge=16, le=4096, unit="px", doc="rendered image width")
    height: int = spec(240, ge=16, le=4096, unit="px", doc="rendered image height")
    fps: float = spec(30.0, gt=0.0, le=240.0, unit="Hz", doc="frames per second of simulated time")
    hfov_deg: float = spec(60.0, gt=5.0, lt=179.0, unit="deg", doc="horizontal field of view")
    depth: bool = spec(False, doc="also render an aligned depth image (RGB-D)")


@dataclass
class NoPanTiltConfig:
    """No camera head: the camera is fixed to the body."""

    type: Literal["none"]


@dataclass
class SimPanTiltConfig:
    """An interface-level simulated pan-tilt head."""

    type: Literal["sim"]
    pan_range_deg: float = spec(100.0, gt=0.0, le=180.0, unit="deg", doc="+/- this far")
    tilt_range_deg: float = spec(25.0, gt=0.0, le=90.0, unit="deg", doc="+/- this far")
    max_rate_deg: float = spec(80.0, gt=0.0, le=720.0, unit="deg/s", doc="top pan and tilt speed")


@dataclass
class CameraMount:
    """Where the camera sits on the body (m), and its fixed downward/upward tilt (deg)."""

    height: float = spec(0.5, gt=0.0, le=3.0, unit="m", doc="lens height above the floor")
    forward: float = spec(0.1, ge=-1.0, le=1.0, unit="m", doc="lens ahead of the body centre")
    tilt_deg: float = spec(0.0, ge=-60.0, le=60.0, unit="deg", doc="fixed tilt of a camera without a head (negative looks down)")


@dataclass
class SpeakerConfig:
    """Who says the behaviour's phrases."""

    type: Literal["auto", "none", "log", "espeak", "base"] = spec(
        "auto", doc="auto: the base if it can (Kobuki sounds), else espeak-ng on a real robot where installed, "
                    "else the log; base; espeak; log; none")
    voice: str = spec("en", doc="espeak-ng voice")
    words_per_minute: int = spec(160, ge=80, le=450, doc="espeak-ng speaking rate")


@dataclass
class LoopConfig:
    """The control tick and its safety limits."""

    rate: float = spec(20.0, gt=0.0, le=500.0, unit="Hz", doc="ticks per second")
    camera_timeout: float = spec(0.5, gt=0.0, le=30.0, unit="s", doc="stop when no new frame for this long")
    base_timeout: float = spec(0.5, gt=0.0, le=30.0, unit="s", doc="stop when the base has not reported for this long")
    startup_grace: float = spec(3.0, ge=0.0, le=60.0, unit="s", doc="time allowed for the first frame")
    stall_timeout: float = spec(0.5, gt=0.0, le=30.0, unit="s", doc="real robot: a watchdog stops the base when a tick takes this long")
    overrun_limit: int = spec(3, ge=0, doc="stop the run after this many consecutive overruns (0 = only count "
                                         "them); an overrunning tick always sends stop instead of its command")


@dataclass
class SimConfig:
    """How the simulation runs (used when any device is simulated or fake)."""

    world: str = spec("../worlds/default.yaml", doc="world file: next to this config, in the current directory, "
                      "else a shipped world of that name (docs/readme/cli.md)")
    seed: int | None = spec(None, ge=0, doc="random seed of the world (null: the world file's own `seed`; --seed overrides both)")
    step: float = spec(0.005, gt=0.0, le=0.1, unit="s", doc="simulated time per physics step")
    realtime: bool = spec(False, doc="pace the simulation to the wall clock")
    duration: float | None = spec(None, gt=0.0, unit="s", doc="overrides the world's duration")


@dataclass
class NetworkLinkConfig:
    """This robot on a seed 004 camera network (used by `behaviour: {type: navigate}`)."""

    config: str | None = spec(None, doc="the camera network's config file (configs/network/*.yaml): its name, "
                              "key_file and zenoh section; next to this config, else the current directory")
    robot: str = spec("", doc="this robot's name on the network: a robot (its LED marker) of the network's world file")
    guidance_timeout: float = spec(3.0, gt=0.0, le=30.0, unit="s",
                                   doc="no guidance from the network this long: stand still (stale guidance is a stop)")


@dataclass
class SummaryConfig:
    tolerance: float = spec(0.25, gt=0.0, le=5.0, unit="m", doc="distance error counted as 'within tolerance'")


BaseSection = Union[SimBaseConfig, P2OSConfig, KobukiConfig, MavlinkPwmConfig]
CameraSection = Union[SimCameraConfig, OpenCVCameraConfig, RealSenseConfig]
PanTiltSection = Union[NoPanTiltConfig, SimPanTiltConfig, ViscaConfig]
BehaviourSection = Union[FollowConfig, NavigateConfig]


@dataclass
class RobotConfig:
    """A whole robot platform."""

    name: str = spec("robot", doc="platform name, shown in logs")
    description: str = ""
    base: BaseSection = field(default_factory=lambda: SimBaseConfig("sim"))
    camera: CameraSection = field(default_factory=lambda: SimCameraConfig("sim"))
    camera_mount: CameraMount = field(default_factory=CameraMount)
    pantilt: PanTiltSection = field(default_factory=lambda: NoPanTiltConfig("none"))
    # An empty or partial config gets the tracking pipeline and the follow behaviour, what configs/*.yaml use.
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    behaviour: BehaviourSection = field(default_factory=FollowConfig)
    network: NetworkLinkConfig = field(default_factory=NetworkLinkConfig)
    speaker: SpeakerConfig = field(default_factory=SpeakerConfig)
    loop: LoopConfig = field(default_factory=LoopConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    summary: SummaryConfig = field(default_factory=SummaryConfig)
    fake: bool = spec(False, doc="switch every real device to its fake at once (each device also has its own `fake` key)")
    source: str = spec("", doc="(set by the loader) the file this came from")

    @property
    def simulated(self) -> bool:
        """True when any device is simulated, so a world and a simulated clock are needed."""
        return any(getattr(d, "type", "") == "sim" or getattr(d, "fake", False)
                   for d in (self.base, self.camera, self.pantilt))

    @property
    def hardware(self) -> list[str]:
        return [name for name, d in (("base", self.base), ("camera", self.camera), ("pantilt", self.pantilt))
                if getattr(d, "type", "") not in ("sim", "none") and not getattr(d, "fake", False)]

    def world_path(self, override: str | Path | None = None) -> Path:
        """The world file: `override` (`--world`) or `sim.world`, found by core/paths.py's one rule."""
        if override:
            return resolve_world(override, "--world", self.source or None)
        return resolve_world(self.sim.world, "sim.world", self.source or None)


def resolve_config_path(path: str | None) -> Path:
    """The config named on the command line, or the default simulated robot."""
    if path:
        return Path(path)
    here = Path.cwd() / DEFAULT_CONFIG
    return here if here.exists() else shipped("configs") / Path(DEFAULT_CONFIG).name


def load_config(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> RobotConfig:
    """Read, override and validate a config file; every problem in one ConfigError."""
    p = resolve_config_path(str(path) if path else None)
    data = read_yaml(p)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("(top level): expected a mapping of sections (base, camera, ...)", str(p))
    if "source" in data:
        raise ConfigError("source: set by the loader, not by the file", str(p))
    data = apply_overrides(data, list(overrides))
    data["source"] = str(p)
    behaviour = data.get("behaviour")
    if isinstance(behaviour, dict) and "type" not in behaviour:
        # a behaviour section written before `navigate` existed (no `type`) is the follow behaviour, as it was
        data["behaviour"] = {"type": "follow", **behaviour}
    if data.get("fake") is True:
        for section in ("base", "camera", "pantilt"):
            dev = data.get(section)
            if isinstance(dev, dict) and dev.get("type") not in ("sim", "none", None):
                dev["fake"] = True
    cfg = load(RobotConfig, data, source=str(p))
    _cross_checks(cfg, str(p))
    return cfg


def _cross_checks(cfg: RobotConfig, source: str) -> None:
    problems = []
    if cfg.loop.camera_timeout < 1.0 / cfg.loop.rate:
        problems.append(f"loop.camera_timeout: {cfg.loop.camera_timeout} s is shorter than one tick "
                        f"({1.0 / cfg.loop.rate:.3f} s), expected at least one tick")
    fps = getattr(cfg.camera, "fps", None)
    if fps and cfg.loop.camera_timeout < 1.0 / fps:
        problems.append(f"loop.camera_timeout: {cfg.loop.camera_timeout} s is shorter than one camera frame "
                        f"({1.0 / fps:.3f} s), expected at least one frame interval")
    if cfg.simulated and cfg.sim.step > 1.0 / cfg.loop.rate:
        problems.append(f"sim.step: {cfg.sim.step} s is longer than one tick, expected at most {1.0 / cfg.loop.rate:.4f}")
    if cfg.behaviour.type == "navigate":
        if cfg.network.config is None:
            problems.append("network.config: null, expected the camera network's config file "
                            "(behaviour.type: navigate takes its goal from the network's guidance)")
        if not cfg.network.robot:
            problems.append('network.robot: "", expected this robot\'s name on the network (a robot of its world file)')
    if problems:
        raise ConfigError(problems, source)


