"""The world file: a YAML description of one simulated scenario, validated like a robot config.

A user writes a new test world (room, targets with shape/colour/size/path,
obstacles, occluders, distractors, lighting, camera noise, scripted faults)
without code; `load_world` reports every bad key at once by its path, e.g.
`targets.0.path.speed: -1.0 is out of range, expected at least 0 m/s`.

Coordinates (REP-103, metres): the room spans (0, 0) to (width, depth) on
the floor, x east, y north, z up; theta counter-clockwise from +x.
Colours are [r, g, b] in 0..255 (RGB, as people write them; the renderer
converts to OpenCV's BGR). Every key is documented in docs/readme/worlds.md.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from core.schema import apply_overrides, load, read_yaml, spec

log = logging.getLogger(__name__)

Colour = tuple[int, int, int]


def _check_colour(name: str, c: Colour) -> None:
    """Raised as ValueError so the schema loader reports it at the owning object's path."""
    for ch in c:
        if not 0 <= ch <= 255:
            raise ValueError(f"{name}: {list(c)} has a channel out of range, expected [r, g, b] each 0..255")


def _check_window(appear_at: float, disappear_at: float | None) -> None:
    if disappear_at is not None and disappear_at <= appear_at:
        raise ValueError(f"disappear_at: {disappear_at} must be later than appear_at ({appear_at}) s")


@dataclass(frozen=True)
class RobotStart:
    x: float = spec(1.0, doc="start position east", unit="m")
    y: float = spec(1.0, doc="start position north", unit="m")
    theta: float = spec(0.0, ge=-7.0, le=7.0, doc="start heading, CCW from +x", unit="rad")


@dataclass(frozen=True)
class Floor:
    texture: Literal["checker", "plain"] = spec("checker", doc="floor pattern")
    colour_a: Colour = spec((150, 140, 125), doc="first tile colour (plain floors use only this)")
    colour_b: Colour = spec((110, 100, 90), doc="second tile colour")
    tile: float = spec(0.5, gt=0.0, le=10.0, doc="tile edge length", unit="m")
    grain: float = spec(0.25, ge=0.0, le=1.0, doc="strength of a photo-like procedural texture on the floor "
                                                  "(0: flat tiles)")

    def __post_init__(self) -> None:
        _check_colour("colour_a", self.colour_a)
        _check_colour("colour_b", self.colour_b)


@dataclass(frozen=True)
class Room:
    width: float = spec(8.0, gt=0.5, le=200.0, doc="extent along x (east)", unit="m")
    depth: float = spec(6.0, gt=0.5, le=200.0, doc="extent along y (north)", unit="m")
    wall_height: float = spec(2.5, gt=0.2, le=50.0, doc="wall (and ceiling) height", unit="m")
    floor: Floor = spec(default_factory=Floor, doc="floor texture")
    wall_colour: Colour = spec((185, 180, 170), doc="wall paint colour")
    wall_texture: bool = spec(True, doc="draw a faint panel pattern on the walls (gives motion cues)")
    ceiling_colour: Colour = spec((225, 225, 225), doc="ceiling colour")
    wall_grain: float = spec(0.15, ge=0.0, le=1.0, doc="strength of a photo-like procedural texture on the walls "
                                                      "and ceiling (0: flat paint)")

    def __post_init__(self) -> None:
        _check_colour("wall_colour", self.wall_colour)
        _check_colour("ceiling_colour", self.ceiling_colour)


@dataclass(frozen=True)
class PathSpec:
    waypoints: list[tuple[float, float]] = spec(default_factory=lambda: [(4.0, 3.0)],
                                               doc="[[x, y], ...] visited in order", unit="m")
    speed: float = spec(0.0, ge=0.0, le=20.0, doc="speed along the path (0: stands still)", unit="m/s")
    loop: bool = spec(True, doc="after the last waypoint go back to the first and repeat")
    start_delay: float = spec(0.0, ge=0.0, doc="stand at the first waypoint this long first", unit="s")
    pause: float = spec(0.0, ge=0.0, doc="stop this long at each waypoint", unit="s")

    def __post_init__(self) -> None:
        if not self.waypoints:
            raise ValueError("waypoints: empty, expected at least one [x, y]")


@dataclass(frozen=True)
class TargetSpec:
    name: str = spec("target", doc="name used in ground truth and logs")
    shape: Literal["ball", "disc", "person"] = spec("ball", doc="what it looks like")
    colour: Colour = spec((220, 30, 30), doc="colour (person: shirt colour)")
    size: float = spec(0.2, gt=0.0, le=5.0, doc="ball/disc diameter, person shoulder width", unit="m")
    height: float | None = spec(None, ge=0.0, le=50.0,
                                doc="centre height above the floor (null: resting on the floor; "
                                    "person: ignored)", unit="m")
    stature: float = spec(1.7, gt=0.3, le=3.0, doc="person only: overall height", unit="m")
    yaw: float | None = spec(None, doc="disc only: fixed direction its face points (null: always faces "
                                        "the camera)", unit="rad")
    solid: bool = spec(False, doc="blocks the robot body and sonar (e.g. a person)")
    gloss: float = spec(0.5, ge=0.0, le=1.0, doc="ball only: strength of the specular highlight of the light "
                                                  "(0: matte)")
    appear_at: float = spec(0.0, ge=0.0, doc="exists from this time", unit="s")
    disappear_at: float | None = spec(None, ge=0.0, doc="gone from this time (null: never)", unit="s")
    path: PathSpec = spec(default_factory=PathSpec, doc="scripted motion")

    def __post_init__(self) -> None:
        _check_colour("colour", self.colour)
        _check_window(self.appear_at, self.disappear_at)

    @property
    def centre_height(self) -> float:
        """Height (m) of the point ground truth reports: ball/disc centre, person's torso (shirt) centre."""
        if self.shape == "person":
            return self.stature * 0.645
        return self.height if self.height is not None else self.size / 2.0


@dataclass(frozen=True)
class ObstacleSpec:
    shape: Literal["box", "cylinder"] = spec("box", doc="axis-aligned box or upright cylinder")
    x: float = spec(0.0, doc="centre east", unit="m")
    y: float = spec(0.0, doc="centre north", unit="m")
    size: tuple[float, float] = spec((0.5, 0.5), doc="box only: [sx, sy] footprint", unit="m")
    radius: float = spec(0.25, gt=0.0, le=50.0, doc="cylinder only: radius", unit="m")
    height: float = spec(0.5, gt=0.0, le=50.0, doc="height", unit="m")
    colour: Colour = spec((90, 90, 100), doc="colour")
    appear_at: float = spec(0.0, ge=0.0, doc="exists from this time", unit="s")
    disappear_at: float | None = spec(None, ge=0.0, doc="gone from this time (null: never)", unit="s")
    sonar: bool = spec(True, doc="false: range sensors do not see it (a low or sound-absorbing obstacle only "
                                 "the bumper finds)")

    def __post_init__(self) -> None:
        _check_colour("colour", self.colour)
        _check_window(self.appear_at, self.disappear_at)
        if self.size[0] <= 0 or self.size[1] <= 0:
            raise ValueError(f"size: {list(self.size)} must be positive, expected [sx, sy] > 0 m")


@dataclass(frozen=True)
class OccluderSpec:
    x: float = spec(0.0, doc="panel centre east", unit="m")
    y: float = spec(0.0, doc="panel centre north", unit="m")
    width: float = spec(1.0, gt=0.0, le=100.0, doc="panel width", unit="m")
    height: float = spec(1.5, gt=0.0, le=50.0, doc="height of the panel's top edge", unit="m")
    bottom: float = spec(0.0, ge=0.0, le=50.0, doc="height of the panel's bottom edge", unit="m")
    angle: float = spec(0.0, doc="direction the panel runs along, CCW from +x", unit="rad")
    colour: Colour = spec((70, 110, 70), doc="colour")
    appear_at: float = spec(0.0, ge=0.0, doc="exists from this time", unit="s")
    disappear_at: float | None = spec(None, ge=0.0, doc="gone from this time (null: never)", unit="s")

    def __post_init__(self) -> None:
        _check_colour("colour", self.colour)
        _check_window(self.appear_at, self.disappear_at)
        if self.bottom >= self.height:
            raise ValueError(f"bottom: {self.bottom} must be below height ({self.height}) m")


@dataclass(frozen=True)
class DistractorSpec:
    shape: Literal["patch", "ball", "box"] = spec("patch", doc="patch: painted on the nearest wall")
    colour: Colour = spec((30, 120, 220), doc="colour")
    x: float = spec(0.0, doc="centre east", unit="m")
    y: float = spec(0.0, doc="centre north", unit="m")
    z: float | None = spec(None, ge=0.0, doc="centre height (null: patch 1.0 m, others on the floor)", unit="m")
    size: float = spec(0.3, gt=0.0, le=20.0, doc="edge length / diameter", unit="m")

    def __post_init__(self) -> None:
        _check_colour("colour", self.colour)


@dataclass(frozen=True)
class Drift:
    amplitude: float = spec(0.0, ge=0.0, le=1.0, doc="brightness swing as a fraction of brightness")
    period: float = spec(30.0, gt=0.0, doc="period of the swing", unit="s")


@dataclass(frozen=True)
class Lighting:
    brightness: float = spec(1.0, ge=0.0, le=4.0, doc="overall gain on every colour")
    ambient: float = spec(0.45, ge=0.0, le=1.0, doc="share of light that does not depend on surface angle")
    drift: Drift = spec(default_factory=Drift, doc="slow sinusoidal brightness change")
    colour: tuple[float, float, float] = spec((1.0, 1.0, 1.0), doc="illuminant colour as [r, g, b] gains "
                                                                   "(warm light: [1.0, 0.9, 0.75])")

    def __post_init__(self) -> None:
        if not all(0.05 <= c <= 4.0 for c in self.colour):
            raise ValueError(f"colour: {list(self.colour)} has a gain out of range, expected each 0.05..4.0")


@dataclass(frozen=True)
class CameraNoise:
    sigma: float = spec(2.0, ge=0.0, le=100.0, doc="read noise per channel at mid grey and unit gain (grows "
                                                   "with the auto exposure's gain)", unit="grey levels")
    shot: float = spec(2.5, ge=0.0, le=100.0, doc="photon shot noise per channel at mid grey and unit gain "
                                                  "(grows with signal and gain)", unit="grey levels")
    seed: int | None = spec(None, doc="noise seed (null: the world's seed)")


@dataclass(frozen=True)
class AutoExposure:
    enabled: bool = spec(True, doc="steer exposure time, then gain, so the image mean reaches `target` "
                                   "(false: fixed unit exposure)")
    target: float = spec(110.0, gt=0.0, lt=255.0, doc="image mean it steers to", unit="grey levels")
    time_constant: float = spec(0.3, gt=0.0, le=30.0, doc="lag of the control loop", unit="s")
    unit_exposure: float = spec(0.02, gt=0.0, le=1.0, doc="exposure time that shows brightness 1 at its colours",
                                unit="s")
    max_exposure: float = spec(0.033, gt=0.0, le=1.0, doc="longest exposure (a frame at 30 fps); past it the "
                                                          "gain rises", unit="s")
    max_gain: float = spec(8.0, ge=1.0, le=64.0, doc="highest analogue gain")


@dataclass(frozen=True)
class AutoWhiteBalance:
    enabled: bool = spec(True, doc="grey-world white balance (false: the illuminant's colour shows)")
    time_constant: float = spec(1.0, gt=0.0, le=60.0, doc="lag of the control loop", unit="s")
    strength: float = spec(0.7, ge=0.0, le=1.0, doc="share of the grey-world correction applied")


@dataclass(frozen=True)
class LensDistortion:
    k1: float = spec(-0.05, ge=-1.0, le=1.0, doc="radial distortion, r^2 term (negative: barrel)")
    k2: float = spec(0.0, ge=-1.0, le=1.0, doc="radial distortion, r^4 term")


@dataclass(frozen=True)
class CameraModel:
    auto_exposure: AutoExposure = spec(default_factory=AutoExposure, doc="auto exposure with its lag")
    auto_white_balance: AutoWhiteBalance = spec(default_factory=AutoWhiteBalance,
                                                doc="auto white balance with its lag")
    motion_blur: bool = spec(True, doc="blur along the image motion of the camera and each target during the "
                                       "exposure")
    defocus: float = spec(0.6, ge=0.0, le=10.0, doc="lens blur (Gaussian sigma; 0: sharp)", unit="px")
    vignetting: float = spec(0.35, ge=0.0, le=0.9, doc="share of the light lost at the image corners")
    distortion: LensDistortion = spec(default_factory=LensDistortion,
                                      doc="radial lens distortion over the camera's own intrinsics")
    jpeg_quality: int = spec(85, ge=0, le=100, doc="JPEG/MJPEG compression quality (0: uncompressed)")


@dataclass(frozen=True)
class FaultSpec:
    device: Literal["camera", "base", "pantilt"] = spec("camera", doc="which simulated device")
    kind: Literal["freeze", "error"] = spec("freeze", doc="freeze: stops reporting; error: raises DeviceError")
    at: float = spec(0.0, ge=0.0, doc="start time", unit="s")
    duration: float | None = spec(None, gt=0.0, doc="how long (null: to the end)", unit="s")

    def active(self, now: float) -> bool:
        return now >= self.at and (self.duration is None or now < self.at + self.duration)


@dataclass(frozen=True)
class CliffSpec:
    x: float = spec(0.0, doc="centre east", unit="m")
    y: float = spec(0.0, doc="centre north", unit="m")
    size: tuple[float, float] = spec((0.5, 0.5), doc="[sx, sy] extent", unit="m")


@dataclass(frozen=True)
class WorldSpec:
    duration: float = spec(60.0, gt=0.0, le=86400.0, doc="scenario length", unit="s")
    seed: int = spec(0, doc="default random seed (a --seed on the command line wins)")
    robot: RobotStart = spec(default_factory=RobotStart, doc="robot start pose")
    room: Room = spec(default_factory=Room, doc="the room")
    targets: list[TargetSpec] = spec(default_factory=list, doc="things to find and follow")
    obstacles: list[ObstacleSpec] = spec(default_factory=list, doc="block body, sonar and camera")
    occluders: list[OccluderSpec] = spec(default_factory=list, doc="thin panels: block the camera only")
    distractors: list[DistractorSpec] = spec(default_factory=list, doc="coloured things that are not targets")
    lighting: Lighting = spec(default_factory=Lighting, doc="light")
    camera_noise: CameraNoise = spec(default_factory=CameraNoise, doc="image noise")
    camera: CameraModel = spec(default_factory=CameraModel, doc="what the camera does to the picture")
    faults: list[FaultSpec] = spec(default_factory=list, doc="scripted device faults")
    cliffs: list[CliffSpec] = spec(default_factory=list, doc="floor areas that drop away")

    def __post_init__(self) -> None:
        names = [t.name for t in self.targets]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"targets: duplicate name(s) {dup}, expected each target named once")
        w, d = self.room.width, self.room.depth
        if not (0.0 < self.robot.x < w and 0.0 < self.robot.y < d):
            raise ValueError(f"robot: start ({self.robot.x}, {self.robot.y}) is outside the room "
                             f"(0..{w}, 0..{d}) m")
        for i, o in enumerate(self.obstacles):
            if o.appear_at > 0.0:
                continue
            rx, ry = self.robot.x - o.x, self.robot.y - o.y
            inside = (abs(rx) < o.size[0] / 2 and abs(ry) < o.size[1] / 2) if o.shape == "box" else (
                rx * rx + ry * ry < o.radius * o.radius)
            if inside:
                raise ValueError(f"robot: start ({self.robot.x}, {self.robot.y}) is inside obstacles.{i}, "
                                 f"expected a free spot")
        for i, t in enumerate(self.targets):
            for j, (x, y) in enumerate(t.path.waypoints):
                if not (0.0 <= x <= w and 0.0 <= y <= d):
                    raise ValueError(f"targets.{i}.path.waypoints.{j}: ({x}, {y}) is outside the room "
                                     f"(0..{w}, 0..{d}) m")


def load_world(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> WorldSpec:
    """Read, override (`key.path=value`, as `--set`) and validate a world file; ConfigError on any problem."""
    data = read_yaml(path)
    data = apply_overrides(data, list(overrides))
    spec_ = load(WorldSpec, data, source=str(path))
    log.info("world %s: %d target(s), %d obstacle(s), %d occluder(s)", path, len(spec_.targets),
             len(spec_.obstacles), len(spec_.occluders))
    return spec_


def world_from_dict(data: dict, source: str = "world") -> WorldSpec:
    """Validate an in-memory world description (tests, generated scenarios)."""
    return load(WorldSpec, data, source=source)


DEFAULT_WORLD = Path(__file__).resolve().parent.parent / "worlds" / "default.yaml"
