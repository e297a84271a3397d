"""One tick as plain JSON-able data, and back: the shared vocabulary of recordings, replay, plots and the page.

Why plain data: a recording must outlive the classes that wrote it, and the
operator page and `robot plot` read the same fields. Floats go through JSON
unchanged (Python writes the shortest repr that reads back to the same
float), so a replay sees bit-identical base states.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

from behaviours.types import Command
from core.types import BaseState, PanTiltState, Pose2D, RangeReading
from vision.types import Percept


def _num(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else (1e308 if x > 0 else -1e308)
    return x


def _plain(x: Any) -> Any:
    """Anything JSON can hold; unknown objects become their repr (extra fields are for people, not replay)."""
    if isinstance(x, (str, bool, int)) or x is None:
        return x
    if isinstance(x, float):
        return _num(x)
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if hasattr(x, "item") and callable(x.item):  # numpy scalar
        try:
            return _plain(x.item())
        except (TypeError, ValueError):
            pass
    return repr(x)


def base_to_dict(s: BaseState) -> dict[str, Any]:
    return {
        "timestamp": s.timestamp, "x": s.pose.x, "y": s.pose.y, "theta": s.pose.theta, "v": s.v, "w": s.w,
        "bumpers": list(s.bumpers), "cliffs": list(s.cliffs), "wheel_drops": list(s.wheel_drops),
        "ranges": [{"angle": r.angle, "distance": _num(r.distance) if r.distance is not None else None,
                    "x": r.x, "y": r.y, "max_range": r.max_range, "fov": r.fov} for r in s.ranges],
        "battery_voltage": s.battery_voltage, "battery_fraction": s.battery_fraction,
        "motors_enabled": s.motors_enabled, "stalled": list(s.stalled), "pose_source": s.pose_source,
        "extra": _plain(dict(s.extra)),
    }


def base_from_dict(d: Mapping[str, Any]) -> BaseState:
    return BaseState(
        timestamp=d["timestamp"], pose=Pose2D(d["x"], d["y"], d["theta"]), v=d["v"], w=d["w"],
        bumpers=tuple(d["bumpers"]), cliffs=tuple(d["cliffs"]), wheel_drops=tuple(d["wheel_drops"]),
        ranges=tuple(RangeReading(r["angle"], r["distance"], r["x"], r["y"], r["max_range"], r["fov"])
                     for r in d["ranges"]),
        battery_voltage=d["battery_voltage"], battery_fraction=d["battery_fraction"],
        motors_enabled=d["motors_enabled"], stalled=tuple(d["stalled"]), pose_source=d["pose_source"],
        extra=dict(d.get("extra") or {}),
    )


def command_to_dict(c: Command) -> dict[str, Any]:
    return {f.name: _plain(getattr(c, f.name)) for f in dataclasses.fields(c)}


def head_to_dict(h: PanTiltState | None) -> dict[str, Any] | None:
    if h is None:
        return None
    return {"timestamp": h.timestamp, "pan": h.pan, "tilt": h.tilt, "moving": h.moving, "zoom": h.zoom}


def head_from_dict(d: Mapping[str, Any] | None) -> PanTiltState | None:
    if d is None:
        return None
    return PanTiltState(d["timestamp"], d["pan"], d["tilt"], d["moving"], d["zoom"])


def percept_to_dict(p: Percept | None) -> dict[str, Any] | None:
    if p is None:
        return None
    return {
        "timestamp": p.timestamp, "frame_seq": p.frame_seq, "followed_id": p.followed_id,
        "ego_motion": p.ego_motion, "pan": p.pan, "tilt": p.tilt,
        "search_window": None if p.search_window is None else
        [p.search_window.x, p.search_window.y, p.search_window.w, p.search_window.h],
        "stage_times": _plain(dict(p.stage_times)),
        "targets": [{"id": t.id, "box": [t.box.x, t.box.y, t.box.w, t.box.h], "centroid": list(t.centroid),
                     "area": _num(float(t.area)), "bearing": _num(t.bearing), "elevation": _num(t.elevation),
                     "distance": None if t.distance is None else _num(t.distance), "confidence": _num(t.confidence),
                     "age": _num(t.age), "label": t.label, "predicted": t.predicted} for t in p.targets],
    }


def followed(percept: Mapping[str, Any] | None) -> Mapping[str, Any] | None:
    """The followed target of a percept dict (as `Percept.followed`), or None."""
    if not percept:
        return None
    for t in percept.get("targets", ()):
        if t["id"] == percept.get("followed_id"):
            return t
    return None


__all__ = ["base_to_dict", "base_from_dict", "command_to_dict", "head_to_dict", "head_from_dict",
           "percept_to_dict", "followed"]
