"""`robot run --record run.mcap`: every tick to an MCAP file, in Foxglove's well-known schemas where one exists.

An observer of the tick: `__call__` only packs references into a bounded
queue and returns; a writer thread encodes images and writes the file. On
a robot a full queue drops the tick (counted, and logged at the end) rather
than ever delay the loop; in lockstep simulation time is simulated, so the
observer waits for the writer instead (up to 5 s) and the recording is
complete (a replay needs every tick). `__call__` never raises: a broken disk must not
stop the robot.

Channels (topic: schema):
  /camera/image        foxglove.CompressedImage (PNG by default: lossless, so a replay sees the same pixels)
  /camera/annotations  foxglove.ImageAnnotations (the tracker's boxes, id, bearing, distance)
  /camera/depth        foxglove.RawImage (32FC1 metres, exact; only on cameras with depth)
  /base/odom           foxglove.FrameTransform (odom -> base_link)
  /base/state          robot.BaseState (JSON: bumpers, cliffs, ranges, battery, speeds)
  /pantilt             robot.PanTilt (JSON: head position read in the tick)
  /percept             robot.Percept (JSON)
  /command             robot.Command (JSON: the behaviour's decision; "held": why a stop went instead)
  /state               robot.State (JSON: state name, tick, compute time)
  /state/change        robot.StateChange (JSON: from, to, reason)
  /log                 foxglove.Log
  /truth               robot.Truth (JSON, simulation only: the world's body pose and each target)
  /truth/odom          foxglove.FrameTransform (world -> truth_base_link, simulation only)
  /frame               robot.Frame (JSON: seq, capture time, pan/tilt at capture, for replay)
Every per-tick message carries "tick", so a reader can join them. The
resolved config is stored as metadata "config" (and "recording" says how
many ticks were dropped).

Memory is bounded by the queue (`queue_ticks`) and one chunk (`chunk_size`).
The file is written through to the OS after every tick, so a file cut short
by a crash still reads up to its last complete chunk (`robot.mcap_read`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import queue
import threading
from pathlib import Path
from typing import Any, Callable

import cv2
from mcap.writer import CompressionType, Writer

from robot.loop import TickRecord
from robot.tickdata import base_to_dict, command_to_dict, head_to_dict, percept_to_dict, _plain

log = logging.getLogger(__name__)

_OBJ = {"type": "object"}
JSON_SCHEMAS: dict[str, tuple[str, dict]] = {
    "/base/state": ("robot.BaseState", {**_OBJ, "properties": {
        "tick": {"type": "integer"}, "x": {"type": "number"}, "y": {"type": "number"}, "theta": {"type": "number"},
        "v": {"type": "number"}, "w": {"type": "number"}, "bumpers": {"type": "array", "items": {"type": "boolean"}},
        "ranges": {"type": "array"}, "battery_voltage": {"type": ["number", "null"]},
        "battery_fraction": {"type": ["number", "null"]}}}),
    "/pantilt": ("robot.PanTilt", {**_OBJ, "properties": {"tick": {"type": "integer"}, "head": {"type": ["object", "null"]}}}),
    "/percept": ("robot.Percept", {**_OBJ, "properties": {"tick": {"type": "integer"}, "percept": {"type": ["object", "null"]}}}),
    "/command": ("robot.Command", {**_OBJ, "properties": {"tick": {"type": "integer"}, "v": {"type": "number"},
                                                          "w": {"type": "number"}, "reason": {"type": "string"}}}),
    "/state": ("robot.State", {**_OBJ, "properties": {"tick": {"type": "integer"}, "now": {"type": "number"},
                                                      "state": {"type": "string"}, "compute_s": {"type": "number"},
                                                      "overrun": {"type": "boolean"}}}),
    "/state/change": ("robot.StateChange", {**_OBJ, "properties": {
        "tick": {"type": "integer"}, "time": {"type": "number"}, "from": {"type": "string"},
        "to": {"type": "string"}, "reason": {"type": "string"}}}),
    "/truth": ("robot.Truth", _OBJ),
    "/frame": ("robot.Frame", {**_OBJ, "properties": {"tick": {"type": "integer"}, "seq": {"type": "integer"},
                                                      "timestamp": {"type": "number"}}}),
}
_LEVELS = {logging.DEBUG: 1, logging.INFO: 2, logging.WARNING: 3, logging.ERROR: 4, logging.CRITICAL: 5}
_STOP = object()


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


class HeadTap:
    """Wraps the loop's pan/tilt head so the recorder knows the position the behaviour was given this tick."""

    def __init__(self, head: Any) -> None:
        self._head = head
        self.last = None

    def position(self):
        self.last = self._head.position()
        return self.last

    def __getattr__(self, name: str) -> Any:
        return getattr(self._head, name)


class Recorder:
    """The tick observer that writes an MCAP file; also a logging handler source (`log_handler`)."""

    def __init__(self, path: str | Path, config_data: dict | None = None, behaviour: Any = None,
                 head: HeadTap | None = None, truth: Callable[[Any], dict | None] | None = None,
                 block_when_full: bool = False, image_format: str = "png", jpeg_quality: int = 90,
                 queue_ticks: int = 64, chunk_size: int = 1024 * 1024, devices: dict[str, str] | None = None) -> None:
        if image_format not in ("png", "jpeg"):
            raise ValueError(f"--record image format {image_format!r}: expected png or jpeg")
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            from core.errors import ConfigError
            raise ConfigError(f"--record {path}: cannot write the recording ({exc.strerror})") from exc
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="robot-follow")
        self._channels: dict[str, int] = {}
        self._register()
        if config_data is not None:
            self._writer.add_metadata("config", {"yaml": _yaml(config_data)})
        if devices:
            self._writer.add_metadata("devices", devices)
        self._file.flush()
        self.behaviour = behaviour
        self.head = head
        self.truth = truth
        self.block = block_when_full
        self.image_format = image_format
        self.jpeg_quality = int(jpeg_quality)
        self._q: queue.Queue = queue.Queue(maxsize=queue_ticks)
        self.ticks = 0
        self.dropped = 0
        self.written = 0
        self.frames = 0
        self.errors = 0
        self._last_seq: int | None = None
        self._changes_seen = 0
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._thread.start()

    # ---- the tick's side: fast, never raises -------------------------------------------
    def __call__(self, rec: TickRecord) -> None:
        try:
            self._observe(rec)
        except Exception as exc:  # the robot must not stop because its recording failed
            self.errors += 1
            if self.errors == 1:
                log.error("recording %s: %s (further errors counted only)", self.path, exc)

    def _observe(self, rec: TickRecord) -> None:
        if self._closed:
            return
        tick = self.ticks
        self.ticks += 1
        frame = rec.frame
        new_frame = frame is not None and frame.seq != self._last_seq
        if new_frame:
            self._last_seq = frame.seq
        changes = []
        got = getattr(self.behaviour, "changes", None)
        if got is not None and len(got) > self._changes_seen:
            changes = list(got[self._changes_seen:])
            self._changes_seen = len(got)
        head = self.head.last if self.head is not None else None
        truth = None
        if self.truth is not None:
            try:
                truth = self.truth(frame)
            except Exception as exc:
                log.debug("truth for the recording: %s", exc)
        item = (tick, rec, new_frame, changes, head, truth)
        try:
            if self.block:  # simulated time: wait for the writer, but never for a disk that hangs
                self._q.put(item, timeout=5.0)
            else:
                self._q.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    def log_handler(self, clock_now: Callable[[], float], level: int = logging.INFO) -> logging.Handler:
        """A logging handler that records log lines on /log (dropped, never waited for, when the queue is full)."""
        rec = self

        class _Handler(logging.Handler):
            def emit(self, record: logging.LogRecord) -> None:
                if rec._closed or record.name == __name__:
                    return
                try:
                    rec._q.put_nowait(("log", clock_now(), record.levelno, record.getMessage(), record.name,
                                       record.pathname, record.lineno))
                except Exception:
                    pass

        h = _Handler(level)
        return h

    # ---- the writer thread -----------------------------------------------------------------
    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is _STOP:
                return
            try:
                if item[0] == "log":
                    self._write_log(*item[1:])
                else:
                    self._write_tick(*item)
                self._file.flush()  # a crash loses at most the chunk being filled
            except Exception as exc:
                self.errors += 1
                if self.errors == 1:
                    log.error("recording %s: %s (further errors counted only)", self.path, exc)

    def _register(self) -> None:
        from mcap_protobuf.schema import build_file_descriptor_set
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
        from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
        from foxglove_schemas_protobuf.Log_pb2 import Log
        from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

        proto = {"/camera/image": CompressedImage, "/camera/annotations": ImageAnnotations, "/camera/depth": RawImage,
                 "/base/odom": FrameTransform, "/truth/odom": FrameTransform, "/log": Log}
        self._channels.update(register_channels(self._writer, proto, JSON_SCHEMAS))

    def _json(self, topic: str, t: int, data: dict) -> None:
        self._writer.add_message(self._channels[topic], t, json.dumps(data).encode(), t)
        self.written += 1

    def _proto(self, topic: str, t: int, msg: Any) -> None:
        self._writer.add_message(self._channels[topic], t, msg.SerializeToString(), t)
        self.written += 1

    def _write_log(self, now: float, level: int, text: str, name: str, file: str, line: int) -> None:
        from foxglove_schemas_protobuf.Log_pb2 import Log

        t = _ns(now)
        msg = Log(level=_LEVELS.get(level, 0), message=text, name=name, file=file, line=line)
        msg.timestamp.FromNanoseconds(t)
        self._proto("/log", t, msg)

    def _write_tick(self, tick: int, rec: TickRecord, new_frame: bool, changes: list, head: Any,
                    truth: dict | None) -> None:
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

        t = _ns(rec.now)
        frame = rec.frame
        if new_frame:
            fmt = ".png" if self.image_format == "png" else ".jpg"
            # PNG level 1: a third of the default level's CPU for 5 % more bytes (noisy camera images barely compress)
            params = [cv2.IMWRITE_PNG_COMPRESSION, 1] if fmt == ".png" else [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality]
            ok, buf = cv2.imencode(fmt, frame.image, params)
            if ok:
                ft = _ns(frame.timestamp)
                img = CompressedImage(frame_id="camera", data=buf.tobytes(), format=self.image_format)
                img.timestamp.FromNanoseconds(ft)
                self._proto("/camera/image", t, img)
                self.frames += 1
            if frame.depth is not None:
                self._proto("/camera/depth", t, depth_image(frame.depth, frame.timestamp))
            self._json("/frame", t, {"tick": tick, "seq": frame.seq, "timestamp": frame.timestamp,
                                     "pan": frame.pan, "tilt": frame.tilt, "camera_moving": frame.camera_moving,
                                     "width": frame.width, "height": frame.height,
                                     "intrinsics": dataclasses.asdict(frame.intrinsics)})
        if rec.percept is not None and new_frame:
            self._proto("/camera/annotations", t, annotations(rec.percept, rec.percept.timestamp))
        self._json("/percept", t, {"tick": tick, "percept": percept_to_dict(rec.percept)})
        self._json("/base/state", t, {"tick": tick, **base_to_dict(rec.base)})
        self._proto("/base/odom", t, frame_transform("odom", "base_link", rec.base.pose.x, rec.base.pose.y,
                                                     rec.base.pose.theta, rec.base.timestamp))
        self._json("/pantilt", t, {"tick": tick, "head": head_to_dict(head)})
        held = getattr(rec, "held", None)  # why the loop did not send it (None: sent)
        self._json("/command", t, {"tick": tick, **command_to_dict(rec.command),
                                   "held": getattr(held, "value", held)})
        self._json("/state", t, {"tick": tick, "now": rec.now, "state": rec.state_name,
                                 "compute_s": rec.compute_s, "overrun": rec.overrun,
                                 "frame_seq": frame.seq if frame is not None else None})
        for c in changes:
            self._json("/state/change", t, {"tick": tick, "time": c.time, "from": c.source, "to": c.dest,
                                            "reason": c.reason})
        if truth is not None:
            self._json("/truth", t, {"tick": tick, **truth})
            body = truth.get("body")
            if body:
                self._proto("/truth/odom", t, frame_transform("world", "truth_base_link", body["x"], body["y"],
                                                              body["theta"], rec.now))

    def close(self) -> None:
        """Write what is queued, the summary and the footer. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._q.put(_STOP)
        self._thread.join()
        try:
            self._writer.add_metadata("recording", {"ticks": str(self.ticks), "dropped": str(self.dropped),
                                                    "frames": str(self.frames), "errors": str(self.errors)})
            drive = getattr(self.behaviour, "drive_limits", None)
            if drive is not None:  # as the behaviour used them: a base's limits may come from its handshake
                self._writer.add_metadata("behaviour", {"drive_limits": json.dumps(dataclasses.asdict(drive))})
            self._writer.finish()
        finally:
            self._file.close()
        if self.dropped or self.errors:
            log.warning("recording %s: %d of %d ticks dropped, %d write errors", self.path, self.dropped,
                        self.ticks, self.errors)


def register_channels(writer: Writer, proto: dict[str, Any], json_schemas: dict[str, tuple[str, dict]]) -> dict[str, int]:
    """Register one channel per topic: protobuf classes (each schema once) and JSON-schema'd topics; topic -> id.

    Shared by `robot run --record` and `robot overhead --record` so both files read the same way.
    """
    from mcap_protobuf.schema import build_file_descriptor_set

    ids: dict[str, int] = {}
    channels: dict[str, int] = {}
    for topic, cls in proto.items():
        name = cls.DESCRIPTOR.full_name
        if name not in ids:
            ids[name] = writer.register_schema(name, "protobuf", build_file_descriptor_set(cls).SerializeToString())
        channels[topic] = writer.register_channel(topic, "protobuf", ids[name])
    for topic, (name, schema) in json_schemas.items():
        sid = writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
        channels[topic] = writer.register_channel(topic, "json", sid)
    return channels


def annotations(percept: Any, stamp: float):
    """The tracker's boxes as foxglove.ImageAnnotations: a box per target, its id, bearing and distance."""
    from foxglove_schemas_protobuf.Color_pb2 import Color
    from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
    from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
    from foxglove_schemas_protobuf.Point2_pb2 import Point2
    from foxglove_schemas_protobuf.TextAnnotation_pb2 import TextAnnotation

    msg = ImageAnnotations()
    t = _ns(stamp)
    for tg in percept.targets:
        on = tg.id == percept.followed_id
        colour = Color(r=0.1, g=1.0, b=0.2, a=1.0) if on else Color(r=1.0, g=0.8, b=0.1, a=1.0)
        b = tg.box
        pts = PointsAnnotation(type=PointsAnnotation.LINE_LOOP, thickness=2 if on else 1, outline_color=colour,
                               points=[Point2(x=b.x, y=b.y), Point2(x=b.x + b.w, y=b.y),
                                       Point2(x=b.x + b.w, y=b.y + b.h), Point2(x=b.x, y=b.y + b.h)])
        pts.timestamp.FromNanoseconds(t)
        msg.points.append(pts)
        dist = f" {tg.distance:.2f} m" if tg.distance is not None and math.isfinite(tg.distance) else ""
        txt = TextAnnotation(position=Point2(x=b.x, y=max(0, b.y - 2)), font_size=10, text_color=colour,
                             text=f"#{tg.id} {math.degrees(tg.bearing):+.0f}°{dist}")
        txt.timestamp.FromNanoseconds(t)
        msg.texts.append(txt)
    return msg


def depth_image(depth: Any, stamp: float):
    """A depth image (metres) as foxglove.RawImage 32FC1, little-endian: bit-exact for a replay."""
    import numpy as np
    from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

    d = np.ascontiguousarray(depth, dtype="<f4")
    msg = RawImage(frame_id="camera", width=d.shape[1], height=d.shape[0], encoding="32FC1", step=4 * d.shape[1],
                   data=d.tobytes())
    msg.timestamp.FromNanoseconds(_ns(stamp))
    return msg


def frame_transform(parent: str, child: str, x: float, y: float, theta: float, stamp: float):
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform

    ft = FrameTransform(parent_frame_id=parent, child_frame_id=child)
    ft.timestamp.FromNanoseconds(_ns(stamp))
    ft.translation.x, ft.translation.y, ft.translation.z = x, y, 0.0
    ft.rotation.z, ft.rotation.w = math.sin(theta / 2.0), math.cos(theta / 2.0)
    return ft


def sim_truth(world: Any) -> Callable[[Any], dict | None]:
    """Ground truth for the recording: the world's body and, from the rendered frame, each target."""

    def truth(frame: Any) -> dict | None:
        b = world.body
        out: dict[str, Any] = {"time": world.time, "body": {"x": b.x, "y": b.y, "theta": b.theta, "v": b.v, "w": b.w}}
        targets = []
        for i, tg in enumerate(getattr(world, "targets", ())):
            targets.append(_plain(dataclasses.asdict(world.truth(i))))
        out["targets"] = targets
        ft = getattr(frame, "truth", None)
        if ft is not None and dataclasses.is_dataclass(ft):
            out["frame"] = _plain(dataclasses.asdict(ft))
        return out

    return truth


def _yaml(data: dict) -> str:
    import yaml

    return yaml.safe_dump(data, sort_keys=False)


def open_recorder(path: str, robot: Any, loop: Any, image_format: str = "png") -> Recorder:
    """A recorder for this robot and loop: wraps the head, hooks the log, picks the queue policy."""
    from core.schema import dump

    data = dump(robot.config)
    data.pop("source", None)
    head = None
    devices = {"base": getattr(robot.base, "name", ""), "camera": getattr(robot.camera, "name", "")}
    if loop.pantilt is not None:
        head = HeadTap(loop.pantilt)
        loop.pantilt = head
        devices["pantilt_limits"] = json.dumps(dataclasses.asdict(head.limits))
    lockstep = robot.runner is not None and not robot.runner.realtime
    rec = Recorder(path, data, robot.behaviour, head, sim_truth(robot.world) if robot.world is not None else None,
                   block_when_full=lockstep, image_format=image_format, devices=devices)
    # INFO lines (state changes, device events) are recorded whatever --log-level shows on the terminal
    root = logging.getLogger()
    rec._root_level = root.level  # type: ignore[attr-defined]
    for h in root.handlers:
        if h.level == logging.NOTSET:
            h.setLevel(root.level)
    handler = rec.log_handler(robot.clock.now)
    root.addHandler(handler)
    root.setLevel(min(root.level or logging.WARNING, logging.INFO))
    rec._log_handler = handler  # type: ignore[attr-defined]
    return rec


def close_recorder(rec: Recorder) -> None:
    handler = getattr(rec, "_log_handler", None)
    if handler is not None:
        root = logging.getLogger()
        root.removeHandler(handler)
        root.setLevel(rec._root_level)  # type: ignore[attr-defined]
    rec.close()


__all__ = ["Recorder", "HeadTap", "register_channels", "open_recorder", "close_recorder", "annotations", "frame_transform", "sim_truth"]
