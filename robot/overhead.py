"""`robot overhead CONFIG`: seed 003's overhead tracker for a fleet of identical cars.

The tracker goes through the seed's control flow (its Figure 3.3):
calibration (a homography from the camera image to the table in metres),
identification (the controller's ordered car names, given to the cars left
to right), then one report per car per frame: `name, t, x, y, heading, vx,
vy, seen`, written as CSV (`--csv`, exactly those columns) and/or JSON lines
(`--jsonl`), and, with the Zenoh link on, published for the controller
(robot/overhead_link.py). Without the link, calibration is the config's
method and the names are the config's `fleet` (or `--names`).

Sources: a camera index, a video file, a folder of images (robot track's
readers), or the simulated testbed (`--sim WORLD`, fakes/overhead), whose
clock is the frame index over its frame rate; `--truth FILE` then writes the
ground truth in the same columns. Every key is in docs/readme/overhead.md.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Callable, Iterator, Literal, Sequence, TextIO

import cv2
import numpy as np

from core.errors import ConfigError
from core.schema import apply_overrides, load, read_yaml, spec
from vision.overhead.calibrate import Board, CalibrationError, Homography, from_chessboard, from_corners
from vision.overhead.fleet import FleetConfig, FleetTracker, IdentificationError
from vision.overhead.report import COLUMNS, CarReport

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CameraSection:
    source: str = spec("0", doc="camera index, video file or folder of images (ignored with --sim)")
    fps: float = spec(30.0, gt=0.0, doc="frame rate of a folder of images (a video or camera gives its own)", unit="Hz")


@dataclass(frozen=True)
class TableSection:
    width: float = spec(1.2, gt=0.0, doc="long side (seed 003)", unit="m")
    depth: float = spec(0.9, gt=0.0, doc="short side", unit="m")


@dataclass(frozen=True)
class CarSection:
    length: float = spec(0.040, gt=0.0, doc="car body length", unit="m")
    width: float = spec(0.022, gt=0.0, doc="car body width", unit="m")
    max_speed: float = spec(0.3, gt=0.0, doc="top speed (seed 003: 0.3 m/s)", unit="m/s")


@dataclass(frozen=True)
class BoardSection:
    squares_x: int = spec(10, ge=3, doc="chessboard squares along the table's x (squares_x + squares_y odd)")
    squares_y: int = spec(7, ge=3, doc="squares along y")
    square: float = spec(0.08, gt=0.0, doc="square side on the table", unit="m")
    origin: tuple[float, float] = spec((0.2, 0.17), doc="table position of the dark corner square's outer corner", unit="m")


@dataclass(frozen=True)
class CalibrationSection:
    method: Literal["chessboard", "corners", "homography"] = spec("chessboard", doc="how the image maps to the table")
    image: str | None = spec(None, doc="chessboard: an image of the projected board (default: the source's first frame)")
    board: BoardSection = spec(default_factory=BoardSection, doc="the board the controller projects")
    corners: list[tuple[float, float]] = spec(default_factory=list, doc="corners: image px of table (0,0), (W,0), (W,D), (0,D)")
    homography: list[list[float]] = spec(default_factory=list, doc="homography: 3x3 image px -> table m, row by row")


@dataclass(frozen=True)
class TrackerSection:
    threshold: int = spec(110, ge=1, le=254, doc="grey level above which a pixel is a real object (seed 003: 110)")
    dilate: int = spec(0, ge=0, doc="3x3 dilations before closing")
    close: int = spec(7, ge=0, doc="closing ellipse diameter", unit="px")
    stop_speed: float = spec(0.01, ge=0.0, doc="below it orientation is static (seed 003)", unit="m/s")
    lost_after: int = spec(3, ge=1, doc="frames without a blob before a car is lost and searched for")
    psr_doubt: float = spec(6.0, ge=0.0, doc="correlation peak-to-sidelobe ratio below which a track is doubtful")
    accel: float = spec(0.05, gt=0.0, doc="Kalman white-acceleration density", unit="m^2/s^3")


@dataclass(frozen=True)
class LinkSection:
    zenoh: bool = spec(False, doc="talk to the controller over Zenoh (pip install '.[overhead]')")
    prefix: str = spec("overhead", doc="key-expression prefix of every message")
    listen: list[str] = spec(default_factory=lambda: ["tcp/127.0.0.1:7448"], doc="Zenoh endpoints to listen on")
    connect: list[str] = spec(default_factory=list, doc="Zenoh endpoints to connect to (a router or the controller)")
    wait: float = spec(60.0, gt=0.0, doc="longest wait for the controller's calibrate/identify requests", unit="s")


@dataclass(frozen=True)
class OverheadConfig:
    camera: CameraSection = spec(default_factory=CameraSection, doc="where frames come from")
    table: TableSection = spec(default_factory=TableSection, doc="the driving surface")
    car: CarSection = spec(default_factory=CarSection, doc="every car's size (they are identical)")
    fleet: list[str] = spec(default_factory=list, doc="car names, named left to right, when no controller sends them")
    calibration: CalibrationSection = spec(default_factory=CalibrationSection, doc="image -> table homography")
    tracker: TrackerSection = spec(default_factory=TrackerSection, doc="detection and tracking settings")
    link: LinkSection = spec(default_factory=LinkSection, doc="the controller link")
    source: str = spec("", doc="(set by the loader) the config file")


def load_overhead_config(path: str | Path, overrides: Sequence[str] = ()) -> OverheadConfig:
    """Read and validate; ConfigError names every bad key by its path (`tracker.threshold: ...`)."""
    data = read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("(top level): expected a mapping of sections (camera, table, car, ...)", str(path))
    data = apply_overrides(data, list(overrides))
    data["source"] = str(path)
    return load(OverheadConfig, data, str(path))


def fleet_config(cfg: OverheadConfig) -> FleetConfig:
    t = cfg.tracker
    return FleetConfig(threshold=t.threshold, dilate=t.dilate, close=t.close, car_length=cfg.car.length,
                       car_width=cfg.car.width, max_speed=cfg.car.max_speed, stop_speed=t.stop_speed,
                       lost_after=t.lost_after, psr_doubt=t.psr_doubt, accel=t.accel)


# -- frame sources ----------------------------------------------------------------------------------

class FrameSource:
    """Frames with their times; `calibration_frame()` is what the camera sees of the projected board."""

    size: tuple[int, int]

    def frames(self) -> Iterator[tuple[float, np.ndarray]]:
        raise NotImplementedError

    def calibration_frame(self) -> np.ndarray | None:
        return None


class SimSource(FrameSource):
    """The simulated testbed: frame i at t = i / fps, the board rendered when the controller shows it."""

    def __init__(self, world_file: str) -> None:
        from fakes.overhead.testbed import Testbed
        from fakes.overhead.world_file import load_world
        self.testbed = Testbed(load_world(world_file))
        self.size = self.testbed.size

    def frames(self) -> Iterator[tuple[float, np.ndarray]]:
        for i, t in enumerate(self.testbed.times()):
            yield float(t), self.testbed.render(float(t), i)

    def calibration_frame(self) -> np.ndarray:
        return self.testbed.render_board()


class VideoSource(FrameSource):
    """A camera index, a video file or a folder of images; time from the frame rate (live: the clock)."""

    def __init__(self, source: str, fps: float) -> None:
        from robot.track import open_source
        self._it, self.fps, _ = open_source(source, fps)
        self.live = source.isdigit()
        first = next(self._it, None)
        if first is None:
            raise ConfigError(f"{source}: no frames")
        self._first = first
        self.size = (first.shape[1], first.shape[0])

    def frames(self) -> Iterator[tuple[float, np.ndarray]]:
        t0 = time.monotonic()
        i = 0
        frame = self._first
        while frame is not None:
            yield (time.monotonic() - t0 if self.live else i / self.fps), frame
            i += 1
            frame = next(self._it, None)

    def calibration_frame(self) -> np.ndarray:
        return self._first


def calibrate(cfg: OverheadConfig, source: FrameSource) -> Homography:
    """The homography by the config's method; a CalibrationError becomes a ConfigError naming the key."""
    c = cfg.calibration
    try:
        if c.method == "homography":
            H = np.asarray(c.homography, dtype=float)
            if H.shape != (3, 3):
                raise ConfigError(f"calibration.homography: expected 3 rows of 3 numbers, got shape {H.shape}", cfg.source)
            return Homography(H)
        if c.method == "corners":
            return from_corners(c.corners, cfg.table.width, cfg.table.depth)
        if c.image:
            img = cv2.imread(c.image, cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise ConfigError(f"calibration.image: {c.image}: not a readable image", cfg.source)
        else:
            frame = source.calibration_frame()
            if frame is None:
                raise ConfigError("calibration.image: the source shows no board; give an image of it", cfg.source)
            img = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
        b = c.board
        return from_chessboard(img, Board(b.squares_x, b.squares_y, b.square, tuple(b.origin)))
    except CalibrationError as exc:
        raise ConfigError(f"calibration.{c.method}: {exc}", cfg.source) from None


# -- outputs ----------------------------------------------------------------------------------------

class Outputs:
    """CSV (exactly COLUMNS) and JSON lines, either or both; also the simulated truth."""

    def __init__(self, csv_path: str | None, jsonl_path: str | None) -> None:
        self._files: list[TextIO] = []
        self._csv = None
        self._jsonl = None
        if csv_path:
            f = open(csv_path, "w", newline="")
            self._files.append(f)
            self._csv = csv.writer(f)
            self._csv.writerow(COLUMNS)
        if jsonl_path:
            self._jsonl = open(jsonl_path, "w")
            self._files.append(self._jsonl)

    def write(self, reports: Sequence[CarReport]) -> None:
        for r in reports:
            if self._csv is not None:
                self._csv.writerow(r.csv_row())
            if self._jsonl is not None:
                self._jsonl.write(json.dumps(r.as_dict()) + "\n")

    def close(self) -> None:
        for f in self._files:
            f.close()


def read_csv(path: str | Path) -> list[CarReport]:
    """Read a CSV the tracker wrote (empty cells are NaN); a bad row names the file and line."""
    out = []
    with open(path, newline="") as f:
        rows = csv.reader(f)
        head = next(rows, None)
        if head is None or tuple(head) != COLUMNS:
            raise ConfigError(f"first line {head!r}, expected the columns {','.join(COLUMNS)}", str(path))
        for n, row in enumerate(rows, start=2):
            try:
                if len(row) != len(COLUMNS):
                    raise ValueError(f"{len(row)} cells, expected {len(COLUMNS)}")
                nums = [math.nan if c == "" else float(c) for c in row[2:7]]
                if row[7] not in ("0", "1"):
                    raise ValueError(f"seen {row[7]!r}, expected 0 or 1")
                out.append(CarReport(row[0], float(row[1]), *nums, row[7] == "1"))
            except ValueError as exc:
                raise ConfigError(f"line {n}: {exc}", str(path)) from None
    return out


# -- the run ----------------------------------------------------------------------------------------

Observer = Callable[[float, np.ndarray, Sequence[CarReport], FleetTracker], None]


def run(cfg: OverheadConfig, source: FrameSource, outputs: Outputs, names: Sequence[str] = (),
        link: "object | None" = None, duration: float | None = None, truth: Outputs | None = None,
        observers: Sequence[Observer] = ()) -> dict:
    """Calibrate, identify, track every frame; returns a summary (frames, ms per frame, seen share).

    Each observer (`--record`, `--view`) is called with (t, frame, reports, tracker) for every frame whose
    reports were written, after they were written.
    """
    tracker: FleetTracker | None = None
    frames = source.frames()
    steps: list[float] = []
    seen = total = 0
    if link is None:
        tracker = FleetTracker(fleet_config(cfg), calibrate(cfg, source), source.size)
    for t, frame in frames:
        if duration is not None and t > duration:
            break
        if truth is not None and isinstance(source, SimSource):
            truth.write([CarReport(tr.name, tr.t, tr.x, tr.y, tr.heading, tr.vx, tr.vy, tr.visible)
                         for tr in source.testbed.truth(t)])
        if link is not None:
            if tracker is None or not tracker.tracks:
                tracker = _handshake(cfg, source, link, tracker, frame, t, outputs, observers)
                continue
            _answer_late(link, cfg, source, t, frame, tracker)
            reps = _step(tracker, frame, t, steps)
            outputs.write(reps)
            link.publish(reps)
            _notify(observers, t, frame, reps, tracker)
            seen += sum(r.seen for r in reps)
            total += len(reps)
        else:
            assert tracker is not None
            if not tracker.tracks:
                if not names:
                    raise ConfigError("fleet: no car names (give them in the config, with --names, or turn the link on)",
                                      cfg.source)
                try:
                    reps = tracker.identify(frame, list(names), t)
                except IdentificationError as exc:
                    raise ConfigError(str(exc), cfg.source) from None
            else:
                reps = _step(tracker, frame, t, steps)
                seen += sum(r.seen for r in reps)
                total += len(reps)
            outputs.write(reps)
            _notify(observers, t, frame, reps, tracker)
    ms = sorted(1000.0 * s for s in steps)
    return {"frames": len(steps), "ms_median": ms[len(ms) // 2] if ms else math.nan,
            "seen": seen / total if total else math.nan}


def _handshake(cfg: OverheadConfig, source: FrameSource, link, tracker: FleetTracker | None,
               frame: np.ndarray, t: float, outputs: Outputs, observers: Sequence[Observer] = ()) -> FleetTracker:
    """Answer the controller's requests on this frame until it has calibrated and identified the fleet."""
    while tracker is None or not tracker.tracks:
        req = link.next_request()
        if req is None:
            raise ConfigError(f"link.wait: no calibration and identification from the controller within {cfg.link.wait} s")
        if req.kind == "calibrate":
            try:
                tracker = FleetTracker(fleet_config(cfg), calibrate(cfg, source), source.size)
                req.answer({"ok": True, "homography": tracker.hom.H.tolist()})
            except ConfigError as exc:
                req.answer({"ok": False, "error": str(exc)})
        elif tracker is None:
            req.answer({"ok": False, "error": "identify: calibrate first"})
        else:
            try:
                reps = tracker.identify(frame, req.names, t)
            except IdentificationError as exc:
                req.answer({"ok": False, "error": str(exc)})
                continue
            req.answer({"ok": True, "cars": [r.as_dict() for r in reps]})
            outputs.write(reps)
            link.publish(reps)
            _notify(observers, t, frame, reps, tracker)
    return tracker


def _notify(observers: Sequence[Observer], t: float, frame: np.ndarray, reps: Sequence[CarReport],
            tracker: FleetTracker) -> None:
    for ob in observers:
        ob(t, frame, reps, tracker)


def _step(tracker: FleetTracker, frame: np.ndarray, t: float, steps: list[float]) -> list[CarReport]:
    c0 = time.process_time()
    reps = tracker.step(frame, t)
    steps.append(time.process_time() - c0)
    return reps


def _answer_late(link, cfg, source, t, frame, tracker) -> None:
    """Requests while tracking: a new calibration keeps the tracks; identification restarts them."""
    while True:
        req = link.poll_request()
        if req is None:
            return
        if req.kind == "calibrate":
            try:
                hom = calibrate(cfg, source)
                tracker.hom = hom
                req.answer({"ok": True, "homography": hom.H.tolist()})
            except ConfigError as exc:
                req.answer({"ok": False, "error": str(exc)})
        else:
            try:
                reps = tracker.identify(frame, req.names, t)
                req.answer({"ok": True, "cars": [r.as_dict() for r in reps]})
            except IdentificationError as exc:
                req.answer({"ok": False, "error": str(exc)})


# -- command line -----------------------------------------------------------------------------------

def main(args: argparse.Namespace) -> int:
    overrides = list(args.overrides)
    if args.zenoh:
        overrides.append("link.zenoh=true")
    from core.paths import resolve_beside, resolve_world, shipped
    config = args.config or str(shipped("configs") / "overhead" / "table.yaml")
    cfg = load_overhead_config(str(resolve_beside(config, "CONFIG")), overrides)
    if args.sim:
        args.sim = str(resolve_world(args.sim, "--sim"))
    if args.truth and not args.sim:
        raise ConfigError("--truth: only the simulated testbed (--sim WORLD) has a ground truth")
    source: FrameSource = SimSource(args.sim) if args.sim else VideoSource(args.source or cfg.camera.source, cfg.camera.fps)
    names = [n for n in args.names.split(",") if n] if args.names else list(cfg.fleet)
    if args.sim and not names and not cfg.link.zenoh:
        names = [tr.name for tr in sorted(source.testbed.truth(0.0), key=lambda tr: tr.x)]
    outputs = Outputs(args.csv, args.jsonl)
    truth = Outputs(args.truth, None) if args.truth else None
    link = None
    observers: list = []
    try:
        if getattr(args, "record", None):
            observers.append(_open_recorder(args.record, cfg))
        if getattr(args, "view", None):
            observers.append(_open_view(args.view, cfg))
        if cfg.link.zenoh:
            from robot.overhead_link import TrackerLink
            link = TrackerLink(cfg.link)
        summary = run(cfg, source, outputs, names, link, args.duration, truth, observers)
    finally:
        for ob in reversed(observers):
            try:
                ob.close()
            except Exception as exc:  # one broken output must not hide the others' results
                log.error("closing %s: %s", type(ob).__name__, exc)
        outputs.close()
        if truth is not None:
            truth.close()
        if link is not None:
            link.close()
    log.info("overhead: %s", summary)
    print(f"overhead: {summary['frames']} frames tracked, {summary['ms_median']:.2f} ms per frame (median, CPU), "
          f"{100 * summary['seen']:.1f} % of car-frames seen")
    return 0


def _open_recorder(path: str, cfg: OverheadConfig):
    """`--record`: the MCAP writer (robot/overhead_record.py); a missing library names the `record` extra."""
    from core.schema import dump
    from robot.extras import needs_extra

    with needs_extra("robot overhead --record", ConfigError):
        from robot.overhead_record import OverheadRecorder
    data = dump(cfg)
    data.pop("source", None)
    return OverheadRecorder(path, data, (cfg.car.length, cfg.car.width), (cfg.table.width, cfg.table.depth))


def _open_view(spec: str, cfg: OverheadConfig):
    """`--view`: the live page (robot/view/overhead_page.py); a missing aiohttp names the `view` extra."""
    from robot.extras import needs_extra

    with needs_extra("robot overhead --view", ConfigError):
        import aiohttp  # noqa: F401  (the page's server, imported in its thread)
        from robot.view.overhead_page import open_overhead_view
    return open_overhead_view(spec, (cfg.car.length, cfg.car.width))
