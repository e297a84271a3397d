"""The fake EVI camera's mechanism and VISCA command interpreter, packet in, timed replies out.

Message level and sans-I/O: `handle(packet, now, tag)` takes one
FF-terminated packet; `advance(now)` moves the head and schedules
completions; `due(now)` hands back the replies whose time has come, each
with the `tag` of the packet it answers (the IP framing turns the tag into
a sequence number and a peer). Written from the protocol sheet, section
numbers cited; never imports the driver's codec.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from fakes.kinematics import CameraHead
from fakes.visca.models import FAKE_MODELS, FIELD_S, ZOOM_FULL_RANGE_S, ZOOM_STANDARD_SPEED, FakeModel

log = logging.getLogger(__name__)


RECEIVED_KEPT = 10000  # the newest commands kept for tests and fault drills


@dataclass
class FakeOptions:
    """Behaviour knobs for tests and fault drills."""

    model: str = "EVI-D100"
    framing: str = "serial"        # "serial" (RS-232 or raw TCP) or "ip" (Sony VISCA over IP)
    ack_latency: float = 0.004     # s; an ACK comes within one field (section 3.2)
    no_ack: bool = False           # a camera that never acknowledges (or executes) commands
    buffer_full: int = 0           # answer this many commands with "buffer full" (a storm)
    powered: bool = True


@dataclass
class Job:
    """What holds a socket: a quick command (done at `until`) or a motion (done when it arrives)."""

    kind: str        # "quick", "pt", "zoom"
    tag: Any
    until: float = math.inf
    start: float = 0.0   # when its ACK goes out; the completion never precedes it


@dataclass
class Axis:
    pos: float = 0.0
    target: float | None = None   # position move in progress
    rate: float = 0.0             # units/s, signed for a drive; speed magnitude for a move

    def step(self, dt: float, lo: float, hi: float) -> None:
        if self.target is not None:
            gap = self.target - self.pos
            step = self.rate * dt
            if abs(gap) <= step:
                self.pos, self.target, self.rate = self.target, None, 0.0
            else:
                self.pos += math.copysign(step, gap)
        elif self.rate:
            self.pos += self.rate * dt
            if not lo <= self.pos <= hi:  # a drive stops at the mechanical end
                self.pos, self.rate = min(hi, max(lo, self.pos)), 0.0

    @property
    def moving(self) -> bool:
        return self.target is not None or self.rate != 0.0


@dataclass
class Received:
    time: float
    name: str
    packet: bytes


def _nib(value: int, n: int = 4) -> bytes:
    value &= (1 << (4 * n)) - 1
    return bytes((value >> (4 * (n - 1 - i))) & 0xF for i in range(n))


def _unnib(data: bytes, signed: bool = True) -> int:
    v = 0
    for b in data:
        v = (v << 4) | (b & 0xF)
    if signed and v & (1 << (4 * len(data) - 1)):
        v -= 1 << (4 * len(data))
    return v


class FakeCamera:
    """One EVI head: two command sockets, pan/tilt/zoom mechanics, replies with their times."""

    def __init__(self, options: FakeOptions | None = None, head: CameraHead | None = None,
                 address: int | None = 1) -> None:
        self.opt = options or FakeOptions()
        self.model: FakeModel = FAKE_MODELS[self.opt.model]
        self.head = head
        self.address = address          # None until AddressSet where the link needs it
        self.powered = self.opt.powered
        self.pan, self.tilt, self.zoom = Axis(), Axis(), Axis()
        self.focus = Axis(pos=float(self.model.focus_range[0]))
        self.auto_focus = True
        self.one_push_focus = 0       # one-push AF triggers taken (tests)
        # Pan-tiltLimitSet corners (section 5): None = no limit set, the mechanical range applies.
        self.limit_up_right: tuple[int, int] | None = None
        self.limit_down_left: tuple[int, int] | None = None
        self.settings = dict(self.model.settings)  # WB, AE, iris, gain, ... as inquiries report them
        self.sockets: dict[int, Job | None] = {1: None, 2: None}
        self.received: list[Received] = []
        self._out: list[tuple[float, int, bytes, Any]] = []
        self._n = 0
        self._t: float | None = None
        self._buffer_full_left = self.opt.buffer_full
        self.buffer_full_sent = 0  # how often a command found both sockets busy (or a storm was drilled)

    # ---- replies ---------------------------------------------------------------------
    @property
    def _z(self) -> int:
        return (8 + (self.address or 1)) << 4  # section 0: reply header (address + 8) << 4

    def _reply(self, at: float, body: bytes, tag: Any, raw: bool = False) -> None:
        self._n += 1
        self._out.append((at, self._n, body if raw else bytes((self._z,)) + body + b"\xff", tag))

    def due(self, now: float) -> list[tuple[bytes, Any]]:
        self._out.sort(key=lambda e: (e[0], e[1]))
        ready = [e for e in self._out if e[0] <= now]
        self._out = self._out[len(ready):]
        return [(e[2], e[3]) for e in ready]

    # ---- mechanics -------------------------------------------------------------------
    def advance(self, now: float) -> None:
        if self._t is None:
            self._t = now
        dt, self._t = max(0.0, now - self._t), now
        m = self.model
        self.pan.step(dt, *self.pan_range)
        self.tilt.step(dt, *self.tilt_range)
        self.zoom.step(dt, 0, m.zoom_max)
        self.focus.step(dt, *m.focus_range)
        for s, job in self.sockets.items():
            if job is None:
                continue
            finished = (job.kind == "quick" and now >= job.until
                        or job.kind == "focus" and self.focus.target is None
                        or job.kind == "pt" and not (self.pan.target is not None or self.tilt.target is not None)
                        or job.kind == "zoom" and self.zoom.target is None)
            if finished:
                self._complete(s, max(now, job.until if job.kind == "quick" else now))
        if self.head is not None:
            self.head.pan = -math.radians(self.pan.pos / m.pan_per_deg)   # VISCA +pan is right (section 6)
            self.head.tilt = math.radians(self.tilt.pos / m.tilt_per_deg)
            self.head.zoom = self.zoom.pos / m.zoom_max
            self.head.moving = self.pan.moving or self.tilt.moving

    @property
    def pan_range(self) -> tuple[int, int]:
        """Where pan may go: the mechanical range, narrowed by LimitSet corners (section 12.5)."""
        lo, hi = self.model.pan_range
        if self.limit_down_left is not None:
            lo = max(lo, self.limit_down_left[0])
        if self.limit_up_right is not None:
            hi = min(hi, self.limit_up_right[0])
        return lo, max(lo, hi)

    @property
    def tilt_range(self) -> tuple[int, int]:
        lo, hi = self.model.tilt_range
        if self.limit_down_left is not None:
            lo = max(lo, self.limit_down_left[1])
        if self.limit_up_right is not None:
            hi = min(hi, self.limit_up_right[1])
        return lo, max(lo, hi)

    def _complete(self, s: int, at: float) -> None:
        job = self.sockets[s]
        self.sockets[s] = None
        self._reply(max(at, job.start + FIELD_S), bytes((0x50 | s,)), job.tag)  # one command per field

    def _cancel_motion(self, kind: str, now: float, supersede: bool) -> None:
        """Stop a socket's motion job: superseded (completes now) or cancelled (no completion, section 3.1)."""
        for s, job in self.sockets.items():
            if job is not None and job.kind == kind:
                if supersede:
                    self._complete(s, now)
                else:
                    self.sockets[s] = None

    def _clear(self, now: float) -> None:
        """IF_Clear: empty both sockets, cancel what runs (section 3.3)."""
        self.sockets = {1: None, 2: None}
        for axis in (self.pan, self.tilt, self.zoom, self.focus):
            axis.target, axis.rate = None, 0.0

    # ---- packets in ------------------------------------------------------------------
    def handle(self, packet: bytes, now: float, tag: Any = None, ip: bool = False) -> None:
        """One FF-terminated packet from the controller."""
        self.advance(now)
        if len(packet) < 3 or packet[-1] != 0xFF:
            return  # section 12.1: drop runts
        head, msg = packet[0], packet[1:-1]
        at = now + self.opt.ack_latency
        if head == 0x88:
            self._broadcast(packet, msg, at, tag, ip)
            return
        if head & 0xF0 != 0x80 or (head & 0x0F) != (self.address or 1):
            if not ip:
                self._reply(at, packet, tag, raw=True)  # not ours: pass it on round the ring (section 1)
            return
        if len(msg) > 14:
            self._record(now, "too long", packet)
            self._reply(at, b"\x60\x01", tag)  # section 12.1
            return
        if msg[0] & 0xF0 == 0x20 and len(msg) == 1:
            self._cancel(msg[0] & 0x0F, now, at, tag, packet)
        elif msg == b"\x01\x00\x01":
            self._record(now, "IF_Clear", packet)
            self._clear(now)
            self._reply(at, b"\x50", tag)
        elif msg[0] == 0x09:
            self._inquiry(msg, now, at, tag, packet)
        elif msg[0] == 0x01:
            self._command(msg, now, at, tag, packet)
        else:
            self._record(now, "unknown", packet)
            self._reply(at, b"\x60\x02", tag)

    def _record(self, now: float, name: str, packet: bytes) -> None:
        self.received.append(Received(now, name, bytes(packet)))
        if len(self.received) > 2 * RECEIVED_KEPT:  # bounded: a fake may run for hours
            del self.received[:-RECEIVED_KEPT]

    def _broadcast(self, packet: bytes, msg: bytes, at: float, tag: Any, ip: bool) -> None:
        if msg[:1] == b"\x30" and len(msg) == 2 and not ip:
            self._record(at, "AddressSet", packet)
            self.address = msg[1]  # section 4: take n, pass n + 1 on
            self._reply(at, bytes((0x88, 0x30, msg[1] + 1, 0xFF)), tag, raw=True)
            return
        if msg == b"\x01\x00\x01":
            self._record(at, "IF_Clear broadcast", packet)
            self._clear(at)
        if not ip:
            self._reply(at, packet, tag, raw=True)  # broadcasts come back round the ring

    def _cancel(self, s: int, now: float, at: float, tag: Any, packet: bytes) -> None:
        self._record(now, f"Cancel {s}", packet)
        job = self.sockets.get(s)
        if job is None:
            self._reply(at, bytes((0x60 | (s & 0xF), 0x05)), tag)  # no socket (section 3.1)
            return
        self.sockets[s] = None
        if job.kind == "pt":
            for axis in (self.pan, self.tilt):
                axis.target, axis.rate = None, 0.0
        elif job.kind == "zoom":
            self.zoom.target, self.zoom.rate = None, 0.0
        elif job.kind == "focus":
            self.focus.target, self.focus.rate = None, 0.0
        self._reply(at, bytes((0x60 | s, 0x04)), tag)

    def _inquiry(self, msg: bytes, now: float, at: float, tag: Any, packet: bytes) -> None:
        m = self.model
        answers = {
            b"\x09\x00\x02": lambda: m.vendor_id.to_bytes(2, "big") + m.model_id.to_bytes(2, "big")
            + m.rom.to_bytes(2, "big") + b"\x02",
            b"\x09\x04\x00": lambda: b"\x02" if self.powered else b"\x03",
            b"\x09\x04\x47": lambda: _nib(round(self.zoom.pos)),
            b"\x09\x04\x48": lambda: _nib(round(self.focus.pos)),
            b"\x09\x04\x38": lambda: b"\x02" if self.auto_focus else b"\x03",
            b"\x09\x06\x10": lambda: b"\x00\x00",
            b"\x09\x06\x11": lambda: bytes((m.max_pan_byte, m.max_tilt_byte)),
            b"\x09\x06\x12": lambda: _nib(round(self.pan.pos)) + _nib(round(self.tilt.pos)),
            b"\x09\x06\x23": lambda: b"\x00",
            # Camera inquiries an EVI-D100 answers [libvisca `libvisca.h` codes, `libvisca.c` VISCA_get_*
            # reply layouts]: one status byte, or a nibble-split value.
            b"\x09\x04\x22": lambda: _nib(self.settings["id"]),                     # camera ID, 4 nibbles
            b"\x09\x04\x35": lambda: bytes((self.settings["wb_mode"],)),            # WB mode
            b"\x09\x04\x39": lambda: bytes((self.settings["ae_mode"],)),            # AE mode
            b"\x09\x04\x4b": lambda: b"\x00\x00" + _nib(self.settings["iris"], 2),  # iris position
            b"\x09\x04\x4c": lambda: b"\x00\x00" + _nib(self.settings["gain"], 2),  # gain position
            b"\x09\x04\x4a": lambda: b"\x00\x00" + _nib(self.settings["shutter"], 2),  # shutter position
            b"\x09\x04\x3f": lambda: bytes((self.settings["memory"],)),             # last preset recalled
            b"\x09\x04\x17": lambda: bytes((self.settings["keylock"],)),            # 00 off, 02 on
            b"\x09\x04\x33": lambda: bytes((self.settings["backlight"],)),          # 02 on, 03 off
            b"\x09\x06\x06": lambda: bytes((self.settings["datascreen"],)),         # 02 on, 03 off
            b"\x09\x04\x06": lambda: bytes((self.settings["digital_zoom"],)),       # 02 on, 03 off
        }
        fn = answers.get(bytes(msg))
        self._record(now, "inquiry " + msg.hex(" ") if fn else "unknown inquiry", packet)
        self._reply(at, b"\x50" + fn() if fn else b"\x60\x02", tag)

    def _command(self, msg: bytes, now: float, at: float, tag: Any, packet: bytes) -> None:
        action = self._decode(msg)
        self._record(now, action[0] if action else "bad command", packet)
        if action is None:
            self._reply(at, b"\x60\x02", tag)  # unknown command or illegal parameter
            return
        if self.opt.no_ack:
            return
        free = [s for s, j in self.sockets.items() if j is None]
        if not free or self._buffer_full_left > 0:  # section 3.2: both sockets busy
            self._buffer_full_left = max(0, self._buffer_full_left - 1)
            self.buffer_full_sent += 1
            self._reply(at, b"\x60\x03", tag)
            return
        s = free[0]
        self._reply(at, bytes((0x40 | s,)), tag)
        name, kind, run = action
        if kind in ("pt", "drive", "limit") and not self.powered:
            # section 7: Pan-tiltDrive, Absolute, Relative, Home, Reset and LimitSet are not accepted in standby
            self._reply(at, bytes((0x60 | s, 0x41)), tag)
            return
        if kind in ("focus", "focus-rate") and self.auto_focus:
            self._reply(at, bytes((0x60 | s, 0x41)), tag)  # section 8: manual focus while AF is on
            return
        moving = {"drive": "pt", "limit": None, "focus-rate": "focus"}.get(kind, kind)
        if moving is not None:  # a new move of the same mechanism supersedes the running one
            self._cancel_motion(moving, at, supersede=True)
        run()
        job_kind = "quick" if kind in ("drive", "quick", "limit", "focus-rate") else kind
        self.sockets[s] = Job(job_kind, tag, at + FIELD_S if job_kind == "quick" else math.inf, start=at)
        if job_kind != "quick":
            self.advance(now)

    def _decode(self, msg: bytes):
        """(name, kind, effect) for a valid command, None for a syntax error. Effects run on acceptance."""
        m = self.model
        cat, sub, args = msg[1:2], msg[2:3], msg[3:]
        if cat == b"\x06":
            if sub == b"\x01" and len(args) == 4:
                vv, ww, pd, td = args
                if not (1 <= vv <= m.max_pan_byte and 1 <= ww <= m.max_tilt_byte) or pd not in (1, 2, 3) \
                        or td not in (1, 2, 3):
                    return None
                pan_v = {1: -1, 2: 1, 3: 0}[pd] * m.pan_table[vv - 1] * m.pan_per_deg   # 01 left, 02 right
                tilt_v = {1: 1, 2: -1, 3: 0}[td] * m.tilt_table[ww - 1] * m.tilt_per_deg  # 01 up, 02 down
                return ("PanTiltDrive", "drive", lambda: self._drive(pan_v, tilt_v))
            if sub in (b"\x02", b"\x03") and len(args) == 10 and all(b < 0x10 for b in args[2:]):
                vv, ww = args[0], args[1]
                if not (1 <= vv <= m.max_pan_byte and 1 <= ww <= m.max_tilt_byte):
                    return None
                p, t = _unnib(args[2:6]), _unnib(args[6:10])
                rel = sub == b"\x03"
                return ("RelativePosition" if rel else "AbsolutePosition", "pt",
                        lambda: self._goto(p, t, m.pan_table[vv - 1], m.tilt_table[ww - 1], rel))
            if sub == b"\x07" and len(args) == 10 and args[0] in (0, 1) and args[1] in (0, 1) \
                    and all(b < 0x10 for b in args[2:]):
                corner = "up_right" if args[1] == 1 else "down_left"
                if args[0] == 1:  # LimitClear carries 7FFF 7FFF (section 5)
                    if args[2:] != b"\x07\x0f\x0f\x0f\x07\x0f\x0f\x0f":
                        return None
                    return ("LimitClear", "limit", lambda: setattr(self, "limit_" + corner, None))
                p, t = _unnib(args[2:6]), _unnib(args[6:10])
                return ("LimitSet", "limit", lambda: self._limit(corner, p, t))
            if sub == b"\x06" and len(args) == 1 and args[0] in (2, 3, 0x10):  # DataScreen on/off/toggle
                return ("DataScreen", "quick", lambda: self._toggle("datascreen", args[0]))
            if sub in (b"\x04", b"\x05") and not args:  # Home, Reset: the camera's own (top) speed
                return ("Home" if sub == b"\x04" else "Reset", "pt",
                        lambda: self._goto(0, 0, m.pan_table[-1], m.tilt_table[-1], False))
            return None
        if cat == b"\x04":
            if sub == b"\x07" and len(args) == 1:
                a = args[0]
                if a == 0:
                    return ("Zoom stop", "quick", lambda: self._zoom_rate(0, 0))
                if a in (2, 3):
                    return ("Zoom", "quick", lambda: self._zoom_rate(1 if a == 2 else -1, ZOOM_STANDARD_SPEED))
                lo, hi = m.zoom_speeds
                if a >> 4 in (2, 3) and lo <= a & 0xF <= hi:
                    return ("Zoom variable", "quick", lambda: self._zoom_rate(1 if a >> 4 == 2 else -1, a & 0xF))
                return None
            if sub == b"\x47" and len(args) == 4 and all(b < 0x10 for b in args):
                z = _unnib(args, signed=False)
                return ("Zoom direct", "zoom", lambda: self._zoom_to(z))
            if sub == b"\x00" and len(args) == 1 and args[0] in (2, 3):
                return ("Power", "quick", lambda: setattr(self, "powered", args[0] == 2))
            return self._decode_camera(sub, args)
        return None

    def _decode_camera(self, sub: bytes, args: bytes):
        """Focus (section 8) and the on/off camera settings whose state the inquiries report."""
        m = self.model
        lo, hi = m.focus_range
        if sub == b"\x08" and len(args) == 1:
            a = args[0]
            if a == 0:
                return ("Focus stop", "focus-rate", lambda: self._focus_rate(0, 0))
            if a in (2, 3):  # far / near at the standard speed
                return ("Focus", "focus-rate", lambda: self._focus_rate(-1 if a == 2 else 1, ZOOM_STANDARD_SPEED))
            if a >> 4 in (2, 3) and a & 0xF <= 7:
                return ("Focus variable", "focus-rate", lambda: self._focus_rate(-1 if a >> 4 == 2 else 1, a & 0xF))
            return None
        if sub == b"\x48" and len(args) == 4 and all(b < 0x10 for b in args):
            f = _unnib(args, signed=False)
            if not lo <= f <= hi:
                return None  # outside the model's focus range: illegal parameter
            return ("Focus direct", "focus", lambda: self._focus_to(f))
        if sub == b"\x38" and len(args) == 1 and args[0] in (2, 3, 0x10):
            mode = {2: True, 3: False, 0x10: None}[args[0]]
            return ("Focus mode", "quick", lambda: self._set_auto_focus(mode))
        if sub == b"\x18" and args == b"\x01":
            return ("Focus one push", "quick", self._one_push)
        if sub == b"\x06" and len(args) == 1 and args[0] in (2, 3):  # digital zoom on/off
            return ("Digital zoom", "quick", lambda: self._toggle("digital_zoom", args[0]))
        if sub == b"\x33" and len(args) == 1 and args[0] in (2, 3):  # backlight compensation on/off
            return ("Backlight", "quick", lambda: self._toggle("backlight", args[0]))
        if sub == b"\x35" and len(args) == 1 and args[0] in (0, 1, 2, 3, 5):  # WB auto/indoor/outdoor/one push/manual
            return ("WB mode", "quick", lambda: self.settings.__setitem__("wb_mode", args[0]))
        if sub == b"\x39" and len(args) == 1 and args[0] in (0, 3, 0x0A, 0x0B, 0x0D):  # AE modes
            return ("AE mode", "quick", lambda: self.settings.__setitem__("ae_mode", args[0]))
        return None

    def _toggle(self, key: str, arg: int) -> None:
        if arg == 0x10:
            arg = 3 if self.settings[key] == 2 else 2
        self.settings[key] = arg

    def _limit(self, corner: str, p: int, t: int) -> None:
        m = self.model
        p = min(m.pan_range[1], max(m.pan_range[0], p))
        t = min(m.tilt_range[1], max(m.tilt_range[0], t))
        setattr(self, "limit_" + corner, (p, t))

    def _set_auto_focus(self, mode: bool | None) -> None:
        self.auto_focus = (not self.auto_focus) if mode is None else mode
        if self.auto_focus:
            self.focus.target, self.focus.rate = None, 0.0

    def _one_push(self) -> None:
        """One-push AF: focus once and stay in the current mode (the fake has no scene, so it lands at infinity)."""
        self.one_push_focus += 1
        self._focus_to(self.model.focus_range[0])

    def _focus_rate(self, sign: int, p: int) -> None:
        lo, hi = self.model.focus_range
        self.focus.target = None
        self.focus.rate = sign * (hi - lo) / ZOOM_FULL_RANGE_S[p]

    def _focus_to(self, f: int) -> None:
        lo, hi = self.model.focus_range
        self.focus.target = float(min(hi, max(lo, f)))
        self.focus.rate = (hi - lo) / ZOOM_FULL_RANGE_S[7]

    def _drive(self, pan_v: float, tilt_v: float) -> None:
        self.pan.target, self.pan.rate = None, pan_v
        self.tilt.target, self.tilt.rate = None, tilt_v

    def _goto(self, p: int, t: int, pan_dps: float, tilt_dps: float, relative: bool) -> None:
        m = self.model
        if relative:
            p, t = round(self.pan.pos) + p, round(self.tilt.pos) + t
        (plo, phi), (tlo, thi) = self.pan_range, self.tilt_range
        p = min(phi, max(plo, p))   # section 12.5: clamp to the range, or to the LimitSet corners
        t = min(thi, max(tlo, t))
        self.pan.target, self.pan.rate = float(p), pan_dps * m.pan_per_deg
        self.tilt.target, self.tilt.rate = float(t), tilt_dps * m.tilt_per_deg

    def _zoom_rate(self, sign: int, p: int) -> None:
        self.zoom.target = None
        self.zoom.rate = sign * self.model.zoom_max / ZOOM_FULL_RANGE_S[p]

    def _zoom_to(self, z: int) -> None:
        self.zoom.target = float(min(self.model.zoom_max, max(0, z)))
        self.zoom.rate = self.model.zoom_max / ZOOM_FULL_RANGE_S[7]
