"""`robot track SOURCE`: the configured perception over recorded video, one CSV row per frame and target.

SOURCE is a video file, a folder of numbered images (sorted by the numbers
in their names, so img2 comes before img10), or a camera index. Columns
(a contract; keep them): frame (from 0, in source order), id, x, y, w, h,
distance, confidence, followed (1 on the row of the target attention
follows, else 0); a frame where nothing is seen gets one row with only the
frame number. While the followed target's model has lost it, its row stays,
predicted where it was last, with a confidence below `perception.model.lost`.
At the end, frames, ms per frame (median, p95) and frames lost go to the log
(standard error). `--init x,y,w,h` starts on a box in the first frame, as
tracking benchmarks do: with no colour configured the colour class is learnt
from the box. `--annotate OUT.mp4` writes the video with boxes, ids and the
followed target's search window drawn.
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
import re
import statistics
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Iterator, TextIO

import cv2
import numpy as np

from core.errors import ConfigError
from core.schema import apply_overrides, load, read_yaml
from core.types import Intrinsics
from robot.progress import progress
from vision.config import PerceptionConfig
from vision.types import Percept, Rect

if TYPE_CHECKING:
    from vision.pipeline import Pipeline

log = logging.getLogger(__name__)

COLUMNS = ("frame", "id", "x", "y", "w", "h", "distance", "confidence", "followed")
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm", ".webp"}


def parse_box(text: str, flag: str = "--init") -> Rect:
    """`x,y,w,h` in pixels, w and h positive."""
    parts = text.replace(" ", "").split(",")
    try:
        x, y, w, h = (int(round(float(p))) for p in parts)
    except (ValueError, OverflowError):
        raise ConfigError(f"{flag} {text!r}: expected four numbers x,y,w,h (pixels), e.g. {flag} 120,80,40,40") from None
    if w <= 0 or h <= 0:
        raise ConfigError(f"{flag} {text!r}: width and height must be positive pixels")
    return Rect(x, y, w, h)


def load_perception(args: argparse.Namespace) -> PerceptionConfig:
    """The perception config from --perception, --config, or defaults, with --set overrides applied.

    Overrides are written as for the robot config (`perception.tracker=mosse`).
    """
    overrides = list(getattr(args, "overrides", None) or [])
    if getattr(args, "perception", None):
        data = {"perception": read_yaml(args.perception)}
        source = str(args.perception)
    elif getattr(args, "config", None):
        try:
            from robot.config import load_config
            cfg = load_config(args.config, overrides)
            if isinstance(cfg.perception, PerceptionConfig):
                return cfg.perception
        except (ImportError, ConfigError) as exc:
            # The robot config may not know `type: tracking` yet: read its section directly.
            log.debug("robot config loader did not give a tracking perception section (%s)", exc)
        raw = read_yaml(args.config) or {}
        if not isinstance(raw, dict):
            raise ConfigError("expected a mapping at the top level", str(args.config))
        data = {"perception": raw.get("perception") or {}}
        source = str(args.config)
    else:
        data, source = {"perception": {}}, "(defaults)"
    data = apply_overrides(data, [o for o in overrides if o.startswith("perception.")])
    section = data["perception"] or {}
    if isinstance(section, dict) and section.get("type", "tracking") != "tracking":
        raise ConfigError(f"perception.type: {section.get('type')!r}, `robot track` needs type: tracking", source)
    return load(PerceptionConfig, section, source, path="perception")


def _numeric_key(p: Path) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name))


def open_source(source: str, fps: float | None) -> tuple[Iterator[np.ndarray], float, int | None]:
    """Frames (BGR) in source order, the frame rate (Hz), and how many frames there are (None: unknown, a camera)."""
    if source.isdigit():
        cap = cv2.VideoCapture(int(source))
        if not cap.isOpened():
            raise ConfigError(f"camera {source}: cannot open it; check it is plugged in and not in use")
        return _capture_frames(cap, source), fps or cap.get(cv2.CAP_PROP_FPS) or 30.0, None
    path = Path(source)
    if path.is_dir():
        files = sorted((p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES), key=_numeric_key)
        if not files:
            raise ConfigError(f"{source}: no images ({', '.join(sorted(IMAGE_SUFFIXES))}) in this folder")
        return _folder_frames(files), fps or 30.0, len(files)
    if not path.exists():
        raise ConfigError(f"{source}: no such file or folder (expected a video, a folder of images, or a camera index)")
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise ConfigError(f"{source}: OpenCV cannot read this as a video")
    count = cap.get(cv2.CAP_PROP_FRAME_COUNT)  # the container's own count: 0 or junk for some streams
    total = int(count) if math.isfinite(count) and count >= 1 else None
    return _capture_frames(cap, source), fps or cap.get(cv2.CAP_PROP_FPS) or 30.0, total


def _capture_frames(cap: cv2.VideoCapture, name: str) -> Iterator[np.ndarray]:
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield frame
    finally:
        cap.release()


def _folder_frames(files: list[Path]) -> Iterator[np.ndarray]:
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_COLOR)
        if img is None:
            raise ConfigError(f"{f}: not a readable image")
        yield img


def write_rows(writer: "csv._writer", frame: int, percept: Percept) -> None:
    """One row per reported target, or one row with only the frame number when nothing is seen."""
    if not percept.targets:
        writer.writerow([frame, "", "", "", "", "", "", "", ""])
        return
    for t in percept.targets:
        dist = "" if t.distance is None or not math.isfinite(t.distance) else f"{t.distance:.3f}"
        writer.writerow([frame, t.id, t.box.x, t.box.y, t.box.w, t.box.h, dist, f"{t.confidence:.3f}",
                         1 if t.id == percept.followed_id else 0])


def is_lost(percept: Percept, threshold: float) -> bool:
    """No followed target, or one the tracker does not trust this frame (predicted, or below threshold)."""
    f = percept.followed
    return f is None or f.predicted or f.confidence < threshold


def fit_box(box: Rect, width: int, height: int, flag: str = "--init") -> Rect:
    """The box inside a width x height image: refused when less than half of it is in the image
    (a box mostly outside would learn the floor or the wall, not the target), clipped with a warning otherwise."""
    inside = box.clip(width, height)
    text = f"{flag} {box.x},{box.y},{box.w},{box.h}"
    if inside.empty or 2 * inside.area < box.area:
        raise ConfigError(f"{text}: {'all' if inside.empty else 'more than half'} of the box lies outside the "
                          f"{width}x{height} first frame; give a box around the target inside the image")
    if inside != box:
        log.warning("%s reaches outside the %dx%d first frame: clipped to %d,%d,%d,%d", text, width, height,
                    inside.x, inside.y, inside.w, inside.h)
    return inside


def make_pipeline(cfg: PerceptionConfig, image: np.ndarray, init: Rect | None, hfov_deg: float,
                  t: float = 0.0) -> "Pipeline":
    """The pipeline `robot track` runs on a source whose first frame is `image` (started on `init`)."""
    from vision.pipeline import Pipeline  # imported here so `robot --help` and other commands start fast

    h, w = image.shape[:2]
    cam = Intrinsics.from_fov(w, h, math.radians(hfov_deg))
    pipe = Pipeline(cfg, cam)
    if init is not None:
        init = fit_box(init, w, h)
        pipe.start(image, init, t)
    elif not cfg.target.colours:
        raise ConfigError("perception.target.colours is empty: configure a colour class "
                          "(see `robot colours`) or give --init x,y,w,h")
    return pipe


def summary(step_s: list[float], lost: int) -> str:
    """The closing line: frames, ms per frame (median, p95), frames lost."""
    if not step_s:
        return "0 frames"
    ms = sorted(v * 1e3 for v in step_s)
    p95 = ms[min(len(ms) - 1, int(math.ceil(0.95 * len(ms))) - 1)]
    return (f"{len(ms)} frames, {statistics.median(ms):.2f} ms per frame (median), {p95:.2f} ms (p95), "
            f"{lost} frames lost")


def draw(image: np.ndarray, percept: Percept) -> np.ndarray:
    """Boxes (followed green, others yellow), ids, and the followed target's search window (blue)."""
    out = image.copy()
    if percept.search_window is not None:
        w = percept.search_window
        cv2.rectangle(out, (w.x, w.y), (w.x + w.w - 1, w.y + w.h - 1), (255, 120, 0), 1)
    for t in percept.targets:
        colour = (0, 220, 0) if t.id == percept.followed_id else (0, 220, 220)
        b = t.box
        cv2.rectangle(out, (b.x, b.y), (b.x + b.w - 1, b.y + b.h - 1), colour, 2 if not t.predicted else 1)
        label = f"{t.id}" + (f" {t.distance:.2f}m" if t.distance is not None else "")
        cv2.putText(out, label, (b.x, max(10, b.y - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    return out


def run(args: argparse.Namespace) -> int:
    """Track SOURCE and write the CSV; returns the exit code (0 done, 2 for a usage problem)."""
    cfg = load_perception(args)
    init = parse_box(args.init) if args.init else None
    frames, fps, total = open_source(args.source, args.fps)
    if args.max_frames is not None:
        total = min(total, args.max_frames) if total is not None else args.max_frames
    if not (fps > 0 and math.isfinite(fps)):
        fps = 30.0
    out: TextIO = sys.stdout if args.out == "-" else open(args.out, "w", newline="")
    writer_video = None
    pipe: "Pipeline | None" = None
    done = lost = 0
    steps: list[float] = []
    try:
        rows = csv.writer(out)
        rows.writerow(COLUMNS)
        with progress(total, "robot track", unit="frame") as bar:
            for n, image in enumerate(frames):
                if args.max_frames is not None and n >= args.max_frames:
                    break
                t = n / fps
                if pipe is None:
                    pipe = make_pipeline(cfg, image, init, args.hfov, t)
                t0 = time.perf_counter()
                percept = pipe.process(image, t, seq=n)
                steps.append(time.perf_counter() - t0)
                lost += is_lost(percept, cfg.model.lost)
                write_rows(rows, n, percept)
                done += 1
                bar.update(1)
                if args.annotate:
                    if writer_video is None:
                        h, w = image.shape[:2]
                        writer_video = cv2.VideoWriter(args.annotate, cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
                        if not writer_video.isOpened():
                            raise ConfigError(f"--annotate {args.annotate}: OpenCV cannot write an mp4 video there")
                    writer_video.write(draw(image, percept))
        if pipe is None:
            raise ConfigError(f"{args.source}: no frames could be read")
    finally:
        if out is not sys.stdout:
            out.close()
        if writer_video is not None:
            writer_video.release()
    sys.stderr.write(f"robot track: {summary(steps, lost)}\n")
    log.info("tracked %s frames from %s", done, args.source)
    return 0
