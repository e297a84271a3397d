"""`robot replay run.mcap`: perception and behaviour again on the recorded frames and base states; where do they differ?

Why: a change to vision or behaviour can be checked against real runs
without the robot. The replay runs the same `Loop` as `robot run`, fed by
stand-in devices that hand over, tick by tick, the recorded frame, base
state and head position, at the recorded tick times; nothing moves. The
decisions (the state after each tick and the command) are compared with the
recorded ones exactly: with the same code, config and lossless (PNG) frames
they match bit for bit. A JPEG recording changes the pixels perception sees,
so its replay is only as close as the compression allows (reported).
"""

from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, TextIO

from core.errors import ConfigError, RobotError
from core.types import DriveLimits, Frame, Intrinsics, PanTiltLimits, PanTiltState
from robot.mcap_read import decode_depth, decode_image, read_recording
from robot.tickdata import base_from_dict, command_to_dict, head_from_dict

COMMAND_KEYS = ("v", "w", "pan", "tilt", "pan_rate", "tilt_rate", "say")
TOPICS = {"/state", "/base/state", "/pantilt", "/frame", "/camera/image", "/camera/depth", "/command"}


class _ReplayCamera:
    name = "camera (replay)"

    def __init__(self) -> None:
        self.frame: Frame | None = None

    def latest(self) -> Frame | None:
        return self.frame

    def stop(self) -> None:
        pass


class _ReplayBase:
    name = "base (replay)"

    def __init__(self) -> None:
        self.current = None

    def state(self):
        return self.current

    def drive(self, v: float, w: float) -> None:
        pass

    def stop(self) -> None:
        pass


class _ReplayHead:
    name = "pantilt (replay)"

    def __init__(self, limits: PanTiltLimits) -> None:
        self.limits = limits
        self.current: PanTiltState | None = None

    def position(self) -> PanTiltState:
        return self.current if self.current is not None else PanTiltState(0.0)

    def move_to(self, pan: float, tilt: float) -> None:
        pass

    def move_rate(self, pan_rate: float, tilt_rate: float) -> None:
        pass

    def stop(self) -> None:
        pass


@dataclass
class Decision:
    state: str
    command: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        return {"state": self.state, "command": self.command}


def _same(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    for k in COMMAND_KEYS:
        x, y = a.get(k), b.get(k)
        if isinstance(x, float) and isinstance(y, float):
            if not (x == y or (math.isnan(x) and math.isnan(y))):
                return False
        elif x != y:
            return False
    return True


def load_recorded_config(recording: Any, config: str | None, overrides: list[str]):
    """The config to replay with: the file given, else the one stored in the recording; --set applies on top."""
    from robot.config import load_config

    if config:
        return load_config(config, overrides)
    meta = recording.metadata.get("config")
    if not meta or "yaml" not in meta:
        raise ConfigError(f"{recording.path}: the recording holds no config; name one: robot replay FILE --config CONFIG")
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "recorded.yaml"
        p.write_text(meta["yaml"])
        return load_config(p, overrides)


class _ReplayClock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class _ReplayRobot:
    """What the operator page needs to know of the robot it shows, for a replay: nothing here moves."""

    runner = None

    def __init__(self, config: Any, behaviour: Any, base: _ReplayBase) -> None:
        self.config, self.behaviour, self.base = config, behaviour, base
        self.clock = _ReplayClock()


def replay(path: str, config: str | None = None, overrides: list[str] | None = None,
           summary_json: str | None = None, out: TextIO | None = None,
           view: str | None = None) -> tuple[int, dict[str, Any]]:
    """Replay a recording; exit 0 when every decision matched, 1 when one differed.

    With `view`, the operator page shows the replay, paced to the recorded tick times.
    """
    import sys

    from robot.assemble import build_behaviour, build_perception
    from robot.loop import Loop, LoopLimits

    from robot.operator import _need

    _need("mcap", "robot replay", "record")
    out = out or sys.stdout
    rec = read_recording(path, TOPICS)
    cfg = load_recorded_config(rec, config, list(overrides or []))
    states = rec.by_tick("/state")
    if not states:
        raise RobotError(f"{path}: no ticks recorded (is it a `robot run --record` file?)")
    bases, heads, frames, commands = (rec.by_tick(t) for t in ("/base/state", "/pantilt", "/frame", "/command"))
    # a tick's /frame and its /camera/image share the tick's log time (no two ticks share one)
    by_time = {m.log_time: m.data for m in rec.topic("/camera/image")}
    tick_time = {m.data["tick"]: m.log_time for m in rec.topic("/state")}
    frame_ticks = sorted(frames)
    images = {t: by_time[tick_time[t]] for t in frame_ticks if tick_time.get(t) in by_time}
    depth_by_time = {m.log_time: m.data for m in rec.topic("/camera/depth")}
    lossy = any(getattr(m.data, "format", "png") != "png" for m in rec.topic("/camera/image"))
    first = frames[frame_ticks[0]] if frame_ticks else None
    intr = (Intrinsics(**first["intrinsics"]) if first and first.get("intrinsics") else
            Intrinsics.from_fov(cfg.camera.width, cfg.camera.height, math.radians(getattr(cfg.camera, "hfov_deg", 60.0))))
    limits_meta = rec.metadata.get("devices", {}).get("pantilt_limits")
    head_limits = PanTiltLimits(**json.loads(limits_meta)) if limits_meta else None
    perception = build_perception(cfg, intr)
    drive_meta = rec.metadata.get("behaviour", {}).get("drive_limits")  # none in recordings before the chase
    behaviour = build_behaviour(cfg, head_limits, DriveLimits(**json.loads(drive_meta)) if drive_meta else None)
    camera, base = _ReplayCamera(), _ReplayBase()
    head = _ReplayHead(head_limits) if head_limits is not None else None
    lc = cfg.loop
    limits = LoopLimits(1.0 / lc.rate, lc.camera_timeout, lc.base_timeout, lc.startup_grace, 0)
    loop = Loop(camera, base, perception, behaviour, limits, head, perf_counter=lambda: 0.0)
    page, shown = None, None
    if view:
        import time

        from robot.operator import _need

        _need("aiohttp", "--view", "view")
        from robot.view.server import open_view

        shown = _ReplayRobot(cfg, behaviour, base)
        page = open_view(view, shown, loop)
        wall0, t_first = time.monotonic(), states[min(states)]["now"]
    ticks = sorted(states)
    gaps = sum(1 for a, b in zip(ticks, ticks[1:]) if b != a + 1) + (1 if ticks and ticks[0] != 0 else 0)
    first_diff: dict[str, Any] | None = None
    differing = 0
    compared = 0
    stopped = ""
    for t in ticks:
        if t not in bases or t not in commands:
            continue
        if t in frames and t in images:
            f = frames[t]
            d = depth_by_time.get(tick_time[t])
            camera.frame = Frame(decode_image(images[t]), f["timestamp"], f["seq"], intr, f["pan"], f["tilt"],
                                 f["camera_moving"], decode_depth(d) if d is not None else None)
        base.current = base_from_dict(bases[t])
        if head is not None:
            head.current = head_from_dict((heads.get(t) or {}).get("head"))
        if page is not None:  # at the recorded pace, so the page can follow
            shown.clock.t = states[t]["now"]
            lag = (states[t]["now"] - t_first) - (time.monotonic() - wall0)
            if lag > 0:
                time.sleep(lag)
        try:
            tr = loop.tick(states[t]["now"])
        except Exception as exc:  # a changed behaviour may stop where the recording went on
            stopped = f"tick {t}: {type(exc).__name__}: {exc}"
            break
        compared += 1
        held = getattr(tr, "held", None)
        mine = Decision(tr.state_name, {**command_to_dict(tr.command), "held": getattr(held, "value", held)})
        theirs = Decision(states[t]["state"], {k: v for k, v in commands[t].items() if k != "tick"})
        if mine.state != theirs.state or not _same(mine.command, theirs.command):
            differing += 1
            if first_diff is None:
                first_diff = {"tick": t, "time": states[t]["now"], "recorded": theirs.as_dict(),
                              "replayed": mine.as_dict()}
    if page is not None:
        page.close()
    summary = {
        "recording": str(path), "config": cfg.source if config else "(recorded)", "overrides": list(overrides or []),
        "ticks_recorded": len(ticks), "ticks_compared": compared, "frames": len(images),
        "differing_ticks": differing, "first_difference": first_diff, "same": first_diff is None and not stopped,
        "truncated": rec.truncated, "gaps": gaps, "lossy_frames": lossy, "stopped": stopped or None,
        "state_changes": [{"time": c.time, "from": c.source, "to": c.dest, "reason": c.reason}
                          for c in getattr(behaviour, "changes", [])],
    }
    print(format_replay(summary), file=out)
    if summary_json:
        Path(summary_json).write_text(json.dumps(summary, indent=2) + "\n")
    return (0 if summary["same"] else 1), summary


def format_replay(s: Mapping[str, Any]) -> str:
    lines = [f"replayed {s['ticks_compared']} of {s['ticks_recorded']} ticks ({s['frames']} frames) from {s['recording']}"]
    if s["truncated"]:
        lines.append("the recording was cut short: replayed up to its last complete chunk")
    if s["gaps"]:
        lines.append(f"the recording has {s['gaps']} gap(s) (ticks dropped while recording): decisions after one may differ")
    if s["lossy_frames"]:
        lines.append("frames were recorded as JPEG: perception sees compressed pixels, so small differences are expected")
    d = s["first_difference"]
    if d is None and not s["stopped"]:
        lines.append("decisions: identical on every tick")
    if d is not None:
        lines.append(f"decisions differ on {s['differing_ticks']} tick(s); first at tick {d['tick']} (t = {d['time']:.3f} s):")
        for side in ("recorded", "replayed"):
            c = d[side]["command"]
            lines.append(f"  {side:8s}: state {d[side]['state']:<17s} v {c['v']:+.4f} m/s  w {c['w']:+.4f} rad/s"
                         + (f"  pan {c['pan']:+.3f}" if c.get("pan") is not None else "")
                         + (f"  ({c.get('reason')})" if c.get("reason") else ""))
    if s["stopped"]:
        lines.append(f"the replay stopped early: {s['stopped']}")
    return "\n".join(lines)


__all__ = ["replay", "format_replay", "load_recorded_config"]
