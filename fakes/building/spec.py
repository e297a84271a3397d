"""The building world file (worlds/network/*.yaml), validated by the project's schema loader.

Coordinates as every world file: metres, x east, y north, z up, angles
counter-clockwise from +x. Every key is documented in docs/readme/network.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.schema import apply_overrides, load, read_yaml, spec


@dataclass(frozen=True)
class Block:
    """A solid block of the floor plan (walls, the rooms' walls): rendered dark, robots cannot enter it.

    It stands `height` m tall, so a camera does not see what is behind it
    (fakes/building/render.py); glossy areas use only its footprint."""

    x0: float = spec(doc="west edge", unit="m")
    y0: float = spec(doc="south edge", unit="m")
    x1: float = spec(doc="east edge", unit="m")
    y1: float = spec(doc="north edge", unit="m")
    height: float = spec(2.5, ge=0.0, le=50.0, doc="how tall it stands: cameras do not see through it (0: a mark on the floor)", unit="m")

    def __post_init__(self) -> None:
        if self.x1 <= self.x0 or self.y1 <= self.y0:
            raise ValueError(f"block: x1 > x0 and y1 > y0 expected, got {self.x0, self.y0, self.x1, self.y1}")


@dataclass(frozen=True)
class CameraSpec:
    name: str = spec(doc="camera agent name")
    x: float = spec(doc="position east", unit="m")
    y: float = spec(doc="position north", unit="m")
    z: float = spec(4.0, gt=0.5, le=30.0, doc="height above the floor", unit="m")
    yaw: float = spec(0.0, ge=-7.0, le=7.0, doc="floor direction the image's top faces, CCW from +x", unit="rad")
    tilt: float = spec(0.0, ge=0.0, le=1.2, doc="tilt from straight down toward the image's top", unit="rad")
    fov: float = spec(1.6, gt=0.2, lt=3.0, doc="horizontal field of view", unit="rad")
    width: int = spec(640, ge=64, le=4096, doc="image width", unit="px")
    height: int = spec(480, ge=48, le=4096, doc="image height", unit="px")
    killed_at: float | None = spec(None, ge=0.0, doc="fault: the camera dies at this time", unit="s")
    moved_at: float | None = spec(None, ge=0.0, doc="fault: the camera is turned by move_yaw at this time", unit="s")
    move_yaw: float = spec(0.0, ge=-7.0, le=7.0, doc="how far the camera is turned when moved", unit="rad")


@dataclass(frozen=True)
class RobotSpec:
    name: str = spec(doc="robot name (its marker's name)")
    rows: tuple[tuple[str, ...], ...] = spec(doc="marker strip colours, front row first, left to right: R or B")
    waypoints: tuple[tuple[float, float], ...] = spec(doc="patrol path while not navigating (loops)")
    speed: float = spec(0.5, ge=0.0, le=3.0, doc="patrol speed", unit="m/s")
    radius: float = spec(0.25, gt=0.05, le=1.0, doc="body radius", unit="m")
    marker_height: float = spec(0.45, gt=0.05, le=2.0, doc="marker plane above the floor", unit="m")
    strip_length: float = spec(0.24, gt=0.01, le=1.0, doc="LED strip length", unit="m")
    strip_width: float = spec(0.04, gt=0.001, le=0.5, doc="LED strip width (seed: length/6)", unit="m")
    start_delay: float = spec(0.0, ge=0.0, doc="stand still this long first", unit="s")

    def __post_init__(self) -> None:
        for row in self.rows:
            for c in row:
                if c not in ("R", "B"):
                    raise ValueError(f"rows: colour {c!r} is not R or B")
        if len(self.waypoints) < 1:
            raise ValueError("waypoints: at least one point expected")


@dataclass(frozen=True)
class LightSpec:
    """A spurious red or blue light: a lamp (round), a sign (a bar), optionally blinking."""

    colour: str = spec(doc="R or B")
    x: float = spec(doc="east", unit="m")
    y: float = spec(doc="north", unit="m")
    z: float = spec(0.0, ge=0.0, le=10.0, doc="height", unit="m")
    length: float = spec(0.2, gt=0.0, le=5.0, doc="extent along its angle", unit="m")
    width: float = spec(0.2, gt=0.0, le=5.0, doc="extent across", unit="m")
    angle: float = spec(0.0, ge=-7.0, le=7.0, doc="orientation", unit="rad")
    blink: float = spec(0.0, ge=0.0, le=50.0, doc="on/off rate (0: always on)", unit="Hz")


@dataclass(frozen=True)
class PersonSpec:
    name: str = spec(doc="person")
    waypoints: tuple[tuple[float, float], ...] = spec(doc="walking path (loops); one point: stands still")
    speed: float = spec(1.0, ge=0.0, le=3.0, doc="walking speed", unit="m/s")
    colour: tuple[int, int, int] = spec((90, 110, 70), doc="clothes, RGB")
    wave_from: float | None = spec(None, ge=0.0, doc="starts waving (a call) at this time", unit="s")
    wave_until: float | None = spec(None, ge=0.0, doc="stops waving", unit="s")


@dataclass(frozen=True)
class PartitionSpec:
    """Fault: from `at` to `until`, the cameras in `group` cannot reach the others."""

    at: float = spec(ge=0.0, doc="start", unit="s")
    until: float = spec(ge=0.0, doc="end", unit="s")
    group: tuple[str, ...] = spec(doc="cameras cut off from the rest")


@dataclass(frozen=True)
class BuildingSpec:
    seed: int = spec(0, doc="random seed (camera noise, blinking phases)")
    width: float = spec(14.0, gt=1.0, le=500.0, doc="floor extent east", unit="m")
    depth: float = spec(10.0, gt=1.0, le=500.0, doc="floor extent north", unit="m")
    blocks: tuple[Block, ...] = spec((), doc="solid blocks: walls and rooms")
    glossy: tuple[Block, ...] = spec((), doc="floor areas that reflect the robots' markers")
    cameras: tuple[CameraSpec, ...] = spec((), doc="ceiling/wall cameras (1-16)")
    robots: tuple[RobotSpec, ...] = spec((), doc="robots with LED markers")
    lights: tuple[LightSpec, ...] = spec((), doc="spurious red/blue lights")
    people: tuple[PersonSpec, ...] = spec((), doc="people walking or waving")
    partitions: tuple[PartitionSpec, ...] = spec((), doc="network partitions")
    noise: float = spec(4.0, ge=0.0, le=50.0, doc="camera pixel noise (1 sigma)", unit="grey levels")

    def __post_init__(self) -> None:
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"cameras: names must be unique, got {names}")
        if not 1 <= len(self.cameras) <= 16:
            raise ValueError(f"cameras: 1-16 expected, got {len(self.cameras)}")


def load_building(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> BuildingSpec:
    """Read, override and validate a building world file; ConfigError naming the key on any problem."""
    data = apply_overrides(read_yaml(path), list(overrides))
    return load(BuildingSpec, data, source=str(path))
