"""The overhead world file: one simulated testbed scenario (worlds/overhead/*.yaml).

Table coordinates in metres: the table spans (0, 0) to (width, depth), x
along the long side, y along the short one, z up; headings in radians
counter-clockwise from +x. Car colours are [r, g, b] albedo 0..255 (as
people write them). Validated like a robot config: every bad key is named
by its path. Every key is documented in docs/readme/overhead.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Union

from core.schema import apply_overrides, load, read_yaml, spec


@dataclass(frozen=True)
class Table:
    width: float = spec(1.2, gt=0.0, doc="long side (seed 003: a 1.2 x 0.9 m melamine sheet)", unit="m")
    depth: float = spec(0.9, gt=0.0, doc="short side", unit="m")


@dataclass(frozen=True)
class Camera:
    width: int = spec(640, ge=64, doc="image width", unit="px")
    height: int = spec(480, ge=48, doc="image height", unit="px")
    fps: float = spec(30.0, gt=0.0, doc="frame rate (seed 003: the camera's 30 fps)", unit="Hz")
    mount_height: float = spec(1.25, gt=0.1, doc="height of the lens above the table", unit="m")
    hfov: float = spec(60.0, gt=5.0, lt=170.0, doc="horizontal field of view", unit="deg")
    offset: tuple[float, float] = spec((0.0, 0.0), doc="lens position from above the table centre, [x, y]", unit="m")
    tilt: float = spec(0.0, ge=-30.0, le=30.0, doc="tilt of the optical axis from straight down, about the camera's x axis", unit="deg")
    roll: float = spec(0.0, ge=-30.0, le=30.0, doc="tilt about the camera's y axis", unit="deg")
    yaw: float = spec(0.0, ge=-180.0, le=180.0, doc="rotation about the vertical", unit="deg")
    noise: float = spec(2.0, ge=0.0, doc="sensor noise, one sigma", unit="grey levels")
    blur: float = spec(0.7, ge=0.0, doc="optics blur, Gaussian sigma (0: none)", unit="px")


@dataclass(frozen=True)
class Projector:
    roads: bool = spec(True, doc="draw a road grid with lane marks")
    colour_fields: int = spec(4, ge=0, doc="moving coloured ellipses")
    pedestrians: int = spec(6, ge=0, doc="projected walking figures")
    change_every: float = spec(5.0, gt=0.0, doc="the scene's palette and layout change this often", unit="s")
    gain: float = spec(0.30, ge=0.0, le=0.4, doc="how bright projected light looks on the table (camera grey per scene level)")
    plain: tuple[int, int, int] | None = spec(None, doc="project only this [r, g, b] colour (no roads, fields or pedestrians)")


@dataclass(frozen=True)
class CarShape:
    length: float = spec(0.040, gt=0.0, doc="body length (a ZenWheels micro car is about 4 cm)", unit="m")
    width: float = spec(0.022, gt=0.0, doc="body width", unit="m")


@dataclass(frozen=True)
class Loop:
    type: Literal["loop"]
    centre: tuple[float, float] = spec(doc="ellipse centre", unit="m")
    radii: tuple[float, float] = spec(doc="ellipse half-axes [x, y]", unit="m")
    speed: float = spec(0.2, ge=0.0, le=0.5, doc="speed along the path", unit="m/s")
    phase: float = spec(0.0, doc="start angle on the ellipse", unit="rad")
    clockwise: bool = spec(False, doc="direction of travel")
    stops: list[tuple[float, float]] = spec(default_factory=list, doc="[from, to] times the car stands still", unit="s")


@dataclass(frozen=True)
class Waypoints:
    type: Literal["waypoints"]
    points: list[tuple[float, float]] = spec(doc="corners of the path; corners are rounded", unit="m")
    speed: float = spec(0.2, ge=0.0, le=0.5, doc="speed along the path", unit="m/s")
    loop: bool = spec(False, doc="back to the first point and round again; otherwise the car stops at the end")
    stops: list[tuple[float, float]] = spec(default_factory=list, doc="[from, to] times the car stands still", unit="s")


@dataclass(frozen=True)
class Still:
    type: Literal["still"]
    x: float = spec(doc="position", unit="m")
    y: float = spec(doc="position", unit="m")
    heading: float = spec(0.0, doc="heading", unit="rad")
    spin: float = spec(0.0, doc="turn on the spot at this rate (0: stand still)", unit="rad/s")


@dataclass(frozen=True)
class Random:
    type: Literal["random"]
    region: tuple[float, float, float, float] = spec(doc="[x0, y0, x1, y1] the car stays inside", unit="m")
    speed: float = spec(0.2, ge=0.0, le=0.5, doc="speed along the path", unit="m/s")
    seed: int = spec(0, doc="path seed (added to the world's)")
    points: int = spec(8, ge=3, doc="random corners on the closed path")


Path_ = Union[Loop, Waypoints, Still, Random]


@dataclass(frozen=True)
class Car:
    name: str = spec(doc="ground-truth name (the tracker names cars itself, left to right)")
    path: Path_ = spec(doc="how it moves: loop, waypoints, still or random")
    colour: tuple[int, int, int] = spec((235, 235, 230), doc="body albedo [r, g, b] 0..255; black [30, 30, 32], white [235, 235, 230]")

    def __post_init__(self) -> None:
        if any(not 0 <= c <= 255 for c in self.colour):
            raise ValueError(f"colour: {list(self.colour)} has a channel out of range, expected [r, g, b] each 0..255")


@dataclass(frozen=True)
class Hand:
    start: float = spec(doc="time the hand enters", unit="s")
    start_at: tuple[float, float] = spec(doc="palm centre at the start", unit="m")
    end_at: tuple[float, float] = spec(doc="palm centre at the end", unit="m")
    duration: float = spec(2.0, gt=0.0, doc="time to cross", unit="s")
    hold: float = spec(0.0, ge=0.0, doc="the palm rests half way this long", unit="s")


@dataclass(frozen=True)
class Light:
    t: float = spec(doc="time", unit="s")
    level: float = spec(1.0, ge=0.5, le=1.6, doc="room light relative to nominal (linear between key frames)")


@dataclass(frozen=True)
class Board:
    squares_x: int = spec(10, ge=3, doc="squares along x (squares_x + squares_y odd)")
    squares_y: int = spec(7, ge=3, doc="squares along y")
    square: float = spec(0.08, gt=0.0, doc="square side", unit="m")
    origin: tuple[float, float] = spec((0.2, 0.17), doc="table position of the board's first (dark) square's outer corner", unit="m")


@dataclass(frozen=True)
class OverheadWorld:
    duration: float = spec(30.0, gt=0.0, doc="scenario length", unit="s")
    seed: int = spec(0, doc="random seed (noise, scene, random paths)")
    table: Table = spec(default_factory=Table, doc="the driving surface")
    camera: Camera = spec(default_factory=Camera, doc="the overhead camera")
    projector: Projector = spec(default_factory=Projector, doc="the projected scene")
    car: CarShape = spec(default_factory=CarShape, doc="every car's footprint (they are identical)")
    cars: list[Car] = spec(default_factory=list, doc="the fleet")
    hands: list[Hand] = spec(default_factory=list, doc="hands passing over the table")
    lighting: list[Light] = spec(default_factory=list, doc="room light key frames (none: constant 1.0)")
    board: Board = spec(default_factory=Board, doc="the calibration chessboard the controller projects")


def load_world(file: str | Path, overrides: list[str] | None = None) -> OverheadWorld:
    """Read and validate an overhead world file; ConfigError names every bad key by its path."""
    data = read_yaml(file)
    if overrides:
        data = apply_overrides(data, overrides)
    return load(OverheadWorld, data if data is not None else {}, str(file))


def world_from_dict(data: dict) -> OverheadWorld:
    """Validate a world given as data (tests, benchmarks)."""
    return load(OverheadWorld, data)
