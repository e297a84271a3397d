"""`robot overhead --record FILE.mcap`: each frame and each car's report to an MCAP file, for Foxglove or a script.

Channels (topic: schema), every message stamped with the frame's time:
  /camera/image        foxglove.CompressedImage (JPEG: a recording is for looking at; the tracker is not replayed)
  /camera/annotations  foxglove.ImageAnnotations (each car's outline and name on the image)
  /cars                robot.OverheadCars (JSON: {"t", "cars": [the CSV's columns name,t,x,y,heading,vx,vy,seen]})
  /cars/poses          foxglove.FrameTransforms (table -> each seen car, for Foxglove's 3D panel)
  /calibration         robot.OverheadCalibration (JSON: the image -> table homography and the table size;
                       written at the first frame and again whenever the controller recalibrates)
One message per channel per reported frame. The resolved config is metadata "config".

Written in the tracker's own thread, unlike `robot run --record`'s writer thread:
no motor waits on this loop, and a recording of every frame is what the
user asked for (a slow disk slows the tracker rather than drop frames).
The channels are registered through robot/record.py's `register_channels`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
from mcap.writer import CompressionType, Writer

from core.errors import ConfigError
from robot.record import _ns, register_channels
from vision.overhead.report import COLUMNS, CarReport

_REPORT = {"type": "object", "properties": {k: {"type": ["number", "null"]} for k in COLUMNS[1:7]}}
_REPORT["properties"].update({"name": {"type": "string"}, "seen": {"type": "boolean"}})
JSON_SCHEMAS: dict[str, tuple[str, dict]] = {
    "/cars": ("robot.OverheadCars", {"type": "object", "properties": {
        "t": {"type": "number"}, "cars": {"type": "array", "items": _REPORT}}}),
    "/calibration": ("robot.OverheadCalibration", {"type": "object", "properties": {
        "t": {"type": "number"}, "homography": {"type": "array"}, "table": {"type": "object"},
        "image_size": {"type": "array"}}}),
}


def car_outline(hom: Any, r: CarReport, length: float, width: float) -> np.ndarray | None:
    """The car's rectangle (front edge first) in image pixels, from its table pose; None when not seen."""
    if not r.seen or not all(math.isfinite(v) for v in (r.x, r.y, r.heading)):
        return None
    c, s = math.cos(r.heading), math.sin(r.heading)
    pts = []
    for dl, dw in ((0.5, 0.5), (0.5, -0.5), (-0.5, -0.5), (-0.5, 0.5)):
        tx = r.x + dl * length * c - dw * width * s
        ty = r.y + dl * length * s + dw * width * c
        pts.append(hom.to_image(tx, ty))
    return np.asarray(pts, dtype=float)


class OverheadRecorder:
    """An observer of `robot.overhead.run`: `(t, frame, reports, tracker)` per reported frame; `close()` finishes."""

    def __init__(self, path: str | Path, config_data: dict | None, car_size: tuple[float, float],
                 table: tuple[float, float], jpeg_quality: int = 85) -> None:
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
        from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
        from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations

        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise ConfigError(f"--record {path}: cannot write the recording ({exc.strerror})") from exc
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="robot-follow overhead")
        self._channels = register_channels(self._writer, {"/camera/image": CompressedImage,
                                                          "/camera/annotations": ImageAnnotations,
                                                          "/cars/poses": FrameTransforms}, JSON_SCHEMAS)
        if config_data is not None:
            import yaml

            self._writer.add_metadata("config", {"yaml": yaml.safe_dump(config_data, sort_keys=False)})
        self.car_size = car_size
        self.table = table
        self.quality = int(jpeg_quality)
        self.frames = 0
        self._H: list | None = None
        self._closed = False

    def __call__(self, t: float, frame: np.ndarray, reports: Sequence[CarReport], tracker: Any) -> None:
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

        ns = _ns(t)
        H = tracker.hom.H.tolist()
        if H != self._H:
            self._H = H
            self._json("/calibration", ns, {"t": t, "homography": H, "image_size": [frame.shape[1], frame.shape[0]],
                                            "table": {"width": self.table[0], "depth": self.table[1]}})
        ok, buf = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        if ok:
            img = CompressedImage(frame_id="camera", data=buf.tobytes(), format="jpeg")
            img.timestamp.FromNanoseconds(ns)
            self._proto("/camera/image", ns, img)
        self._proto("/camera/annotations", ns, self._annotations(ns, reports, tracker.hom))
        self._proto("/cars/poses", ns, _poses(ns, reports))
        self._json("/cars", ns, {"t": t, "cars": [r.as_dict() for r in reports]})
        self.frames += 1

    def _annotations(self, ns: int, reports: Sequence[CarReport], hom: Any):
        from foxglove_schemas_protobuf.Color_pb2 import Color
        from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
        from foxglove_schemas_protobuf.Point2_pb2 import Point2
        from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
        from foxglove_schemas_protobuf.TextAnnotation_pb2 import TextAnnotation

        msg = ImageAnnotations()
        colour = Color(r=0.1, g=1.0, b=0.2, a=1.0)
        for r in reports:
            box = car_outline(hom, r, *self.car_size)
            if box is None:
                continue
            pts = PointsAnnotation(type=PointsAnnotation.LINE_LOOP, thickness=2, outline_color=colour,
                                   points=[Point2(x=float(x), y=float(y)) for x, y in box])
            pts.timestamp.FromNanoseconds(ns)
            msg.points.append(pts)
            txt = TextAnnotation(position=Point2(x=float(box[:, 0].min()), y=float(max(0.0, box[:, 1].min() - 3))),
                                 font_size=10, text_color=colour, text=r.name)
            txt.timestamp.FromNanoseconds(ns)
            msg.texts.append(txt)
        return msg

    def _json(self, topic: str, ns: int, data: dict) -> None:
        self._writer.add_message(self._channels[topic], ns, json.dumps(data).encode(), ns)

    def _proto(self, topic: str, ns: int, msg: Any) -> None:
        self._writer.add_message(self._channels[topic], ns, msg.SerializeToString(), ns)

    def close(self) -> None:
        """The summary and the footer; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.add_metadata("recording", {"frames": str(self.frames)})
            self._writer.finish()
        finally:
            self._file.close()


def _poses(ns: int, reports: Sequence[CarReport]):
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from robot.record import frame_transform

    msg = FrameTransforms()
    for r in reports:
        if r.seen and math.isfinite(r.x) and math.isfinite(r.heading):
            msg.transforms.append(frame_transform("table", r.name, r.x, r.y, r.heading, ns / 1e9))
    return msg


__all__ = ["OverheadRecorder", "car_outline", "JSON_SCHEMAS"]
