"""Sans-I/O Kobuki firmware: fed command bytes and the time, returns the feedback packets it would send.

Written from the fact sheet (../shared/docs/protocols/kobuki.md, "What an
emulator must do"), sharing nothing with drivers.kobuki: its own framing,
its own packet layout. Streams one feedback packet every 20 ms of the time
it is given (sub-payloads 1, 3, 4, 5, 6, 13 with two gyro samples, 16:
L = 77), appends 10, 11, 19 after a Request Extra and 21 after Get
Controller Gain, moves the world's body by wheel speeds with an
acceleration limit, and reports bumpers from world.contacts(), cliffs from
world.cliff_at() and wheel drops set by tests.
"""

from __future__ import annotations

import logging
import math
import struct
from dataclasses import dataclass, field
from typing import Any

from fakes.kinematics import WorldView

log = logging.getLogger(__name__)

PERIOD = 0.020  # s: "streamed back ... at a rate of 20ms" (sheet §1)
WHEEL_BASE = 0.230  # m (sheet §6)
TICKS_PER_METRE = 11724.41658  # sheet §6
MAX_WHEEL_SPEED = 0.70  # m/s (sheet §6, max translational speed)
BUMPER_HALF_SPAN = math.radians(90.0)  # the bumper covers the front half; three 60 deg segments (assumed)
CLIFF_SENSORS = ((0.15, math.radians(45.0)), (0.15, 0.0), (0.15, math.radians(-45.0)))  # left, centre, right (assumed)
CLIFF_ADC_FLOOR, CLIFF_ADC_DROP = 2100, 200  # PSD readings over floor / over a drop (illustrative)
FACTORY_GAINS = (0, 100000, 100, 2000)  # type, P, I, D x1000 (sheet §5, ID 21)


@dataclass
class KobukiFakeOptions:
    """What a test or `robot fake kobuki` may change about the simulated base."""

    watchdog: float | None = 0.5  # s without a base-control command before the wheels stop (real firmware: UNCONFIRMED)
    wheel_accel: float = 1.0  # m/s^2 per wheel (the firmware's wheel PID slews; value assumed)
    hardware_version: tuple[int, int, int] = (1, 0, 4)
    firmware_version: tuple[int, int, int] = (1, 2, 0)  # kobuki_core accepts major 1, recommends 1.2.0
    unique_id: tuple[int, int, int] = (1174405176, 876230724, 1112692821)
    battery_voltage: float = 16.0  # V
    encoder_start: tuple[int, int] = (0, 0)  # ticks, e.g. near 65535 to test wrap
    timestamp_start: int = 0  # ms
    gyro_samples: int = 2  # N in sub-payload 13 (2 or 3)
    gyro_frame_start: int = 0  # frame id of the first raw gyro sample


@dataclass
class Received:
    """One command sub-payload the fake accepted, with the time it arrived."""

    t: float
    ident: int
    name: str
    fields: dict[str, Any] = field(default_factory=dict)


def _pack(*subs: bytes) -> bytes:
    payload = b"".join(subs)
    cs = len(payload)
    for b in payload:
        cs ^= b
    return b"\xaa\x55" + bytes([len(payload)]) + payload + bytes([cs])


def _clamp(x: float, lo: int, hi: int) -> int:
    return max(lo, min(hi, int(round(x))))


class KobukiFirmware:
    """The mainboard: command parser, wheel control, sensor stream."""

    def __init__(self, world: WorldView, options: KobukiFakeOptions | None = None) -> None:
        self.world = world
        self.opt = options or KobukiFakeOptions()
        self.received: list[Received] = []
        self.bad_packets = 0
        self.sounds: list[tuple[float, str, Any]] = []
        self.gp_output = 0x00F0  # power rails on at boot (sheet §8: shadow default)
        self.gains = FACTORY_GAINS
        self.wheel_drop = [False, False]  # left, right: set by tests
        self.over_current = [False, False]
        self.streaming = True  # tests set False to freeze the stream
        self.target = (0.0, 0.0)  # wheel speeds asked for, m/s
        self.wheels = (0.0, 0.0)  # wheel speeds applied, m/s
        self._buf = bytearray()
        self._pending_extra = 0
        self._pending_gain = False
        self._next_due: float | None = None
        self._t_phys: float | None = None
        self._last_cmd: float | None = None
        self._watchdog_fired = False
        self._frame_id = self.opt.gyro_frame_start & 0xFF
        self._t0: float | None = None
        # travel offsets so encoders start at encoder_start whatever the body's history
        self._l0 = world.body.left_travel
        self._r0 = world.body.right_travel

    # ---- commands in -----------------------------------------------------------
    def feed(self, data: bytes, now: float) -> None:
        self._buf += data
        buf = self._buf
        while True:
            i = buf.find(b"\xaa\x55")
            if i < 0:
                del buf[:max(0, len(buf) - 1) if buf[-1:] == b"\xaa" else len(buf)]
                return
            del buf[:i]
            if len(buf) < 3:
                return
            n = buf[2]
            if len(buf) < n + 4:
                return
            cs = 0
            for b in buf[2:n + 4]:
                cs ^= b
            if cs or n < 3:
                self.bad_packets += 1
                log.debug("fake kobuki: dropped a bad command packet")
                del buf[:1]
                continue
            payload = bytes(buf[3:3 + n])
            del buf[:n + 4]
            self._commands(payload, now)

    def _commands(self, payload: bytes, now: float) -> None:
        i = 0
        while i + 2 <= len(payload):
            ident, n = payload[i], payload[i + 1]
            data = payload[i + 2:i + 2 + n]
            i += 2 + n
            if len(data) < n:
                return
            self._command(ident, data, now)

    def _command(self, ident: int, data: bytes, now: float) -> None:
        rec = Received(now, ident, "unknown", {"data": data.hex()})
        if ident == 1 and len(data) == 4:
            speed, radius = struct.unpack("<hh", data)
            rec = Received(now, ident, "base_control", {"speed": speed, "radius": radius})
            self.target = self._wheels_for(speed, radius)
            self._last_cmd = now
            self._watchdog_fired = False
        elif ident == 3 and len(data) == 3:
            note, ms = struct.unpack("<HB", data)
            freq = 1.0 / (note * 0.00000275) if note else 0.0
            rec = Received(now, ident, "sound", {"note": note, "frequency": freq, "duration": ms / 1000.0})
            self.sounds.append((now, "tone", (freq, ms / 1000.0)))
        elif ident == 4 and len(data) == 1:
            rec = Received(now, ident, "sound_sequence", {"sequence": data[0]})
            self.sounds.append((now, "sequence", data[0]))
        elif ident == 9 and len(data) == 2:
            (flags,) = struct.unpack("<H", data)
            rec = Received(now, ident, "request_extra", {"flags": flags})
            self._pending_extra |= flags
        elif ident == 12 and len(data) == 2:
            (self.gp_output,) = struct.unpack("<H", data)
            rec = Received(now, ident, "gp_output", {"bits": self.gp_output})
        elif ident == 13 and len(data) == 13:
            kind, p, i_, d = struct.unpack("<BIII", data)
            self.gains = FACTORY_GAINS if kind == 0 else (1, p, i_, d)
            rec = Received(now, ident, "set_controller_gain", {"type": kind, "p": p, "i": i_, "d": d})
        elif ident == 14 and len(data) == 1:
            rec = Received(now, ident, "get_controller_gain")
            self._pending_gain = True
        self.received.append(rec)
        del self.received[:-5000]

    @staticmethod
    def _wheels_for(speed: int, radius: int) -> tuple[float, float]:
        """(left, right) m/s from (speed mm/s, radius mm): sheet §4.1, emulator inverse."""
        s = speed / 1000.0
        half = WHEEL_BASE / 2.0
        r = radius / 1000.0
        if radius == 0:
            return s, s
        if radius == 1:
            return -s, s
        if radius == -1:
            return s, -s
        if radius > 1:  # speed is the outer (right) wheel's
            return s * (r - half) / (r + half), s
        return s, s * (r + half) / (r - half)

    def commanded_wheels(self, now: float) -> tuple[float, float]:
        """(v m/s, w rad/s) the wheel controllers are driving toward now (after the watchdog and the
        over-current cut-out, before the wheels' slew): for monitors on the fake's side."""
        tl, tr = (0.0, 0.0) if any(self.over_current) else self.target
        if (self.opt.watchdog is not None and self._last_cmd is not None
                and now - self._last_cmd > self.opt.watchdog):
            tl = tr = 0.0
        tl = max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, tl))
        tr = max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, tr))
        return (tl + tr) / 2.0, (tr - tl) / WHEEL_BASE

    # ---- physics and sensors ---------------------------------------------------------
    def _physics(self, now: float) -> None:
        if self._t_phys is None:
            self._t_phys = now
        dt = max(0.0, now - self._t_phys)
        self._t_phys = now
        opt = self.opt
        if (opt.watchdog is not None and self._last_cmd is not None and not self._watchdog_fired
                and now - self._last_cmd > opt.watchdog):
            self._watchdog_fired = True
            if self.target != (0.0, 0.0):
                log.info("fake kobuki: no base control for %.2f s, stopping the wheels", now - self._last_cmd)
            self.target = (0.0, 0.0)
        tl, tr = self.target
        if any(self.over_current):
            tl = tr = 0.0
        tl = max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, tl))
        tr = max(-MAX_WHEEL_SPEED, min(MAX_WHEEL_SPEED, tr))
        step = opt.wheel_accel * dt
        l, r = self.wheels
        l = tl if abs(tl - l) <= step else l + math.copysign(step, tl - l)
        r = tr if abs(tr - r) <= step else r + math.copysign(step, tr - r)
        self.wheels = (l, r)
        self.world.body.command_wheels(l, r)

    def _bumpers(self) -> int:
        bits = 0
        for bearing in self.world.contacts():
            b = math.atan2(math.sin(bearing), math.cos(bearing))
            if abs(b) > BUMPER_HALF_SPAN:
                continue
            bits |= 0x04 if b > BUMPER_HALF_SPAN / 3 else 0x01 if b < -BUMPER_HALF_SPAN / 3 else 0x02
        return bits

    def _cliffs(self) -> tuple[int, tuple[int, int, int]]:
        body = self.world.body
        seen = []
        for dist, ang in CLIFF_SENSORS:
            a = body.theta + ang
            seen.append(bool(self.world.cliff_at(body.x + dist * math.cos(a), body.y + dist * math.sin(a))))
        left, centre, right = seen
        bits = (0x04 if left else 0) | (0x02 if centre else 0) | (0x01 if right else 0)
        adc = tuple(CLIFF_ADC_DROP if s else CLIFF_ADC_FLOOR for s in (right, centre, left))
        return bits, adc  # adc order on the wire: right, central, left

    def feedback_packet(self, t: float) -> bytes:
        """The packet the base would stream at time `t` (s)."""
        body = self.world.body
        opt = self.opt
        if self._t0 is None:
            self._t0 = t
        stamp = (opt.timestamp_start + int(round((t - self._t0) * 1000.0))) & 0xFFFF
        enc_l = (opt.encoder_start[0] + int(round((body.left_travel - self._l0) * TICKS_PER_METRE))) & 0xFFFF
        enc_r = (opt.encoder_start[1] + int(round((body.right_travel - self._r0) * TICKS_PER_METRE))) & 0xFFFF
        drop = (0x02 if self.wheel_drop[0] else 0) | (0x01 if self.wheel_drop[1] else 0)
        cliff_bits, cliff_adc = self._cliffs()
        l, r = self.wheels
        pwm_l = _clamp(l / MAX_WHEEL_SPEED * 100.0, -127, 127)
        pwm_r = _clamp(r / MAX_WHEEL_SPEED * 100.0, -127, 127)
        oc = (0x01 if self.over_current[0] else 0) | (0x02 if self.over_current[1] else 0)
        core = struct.pack("<HBBBHHbbBBBB", stamp, self._bumpers(), drop, cliff_bits, enc_l, enc_r, pwm_l, pwm_r,
                           0, 0, _clamp(opt.battery_voltage * 10.0, 0, 255), oc)
        cdeg = int(round(math.degrees(body.theta) * 100.0))
        cdeg = (cdeg + 18000) % 36000 - 18000  # wrapped to [-18000, 18000) (sheet §5.3)
        rate = _clamp(math.degrees(body.w) * 100.0, -32768, 32767)
        raw_z = _clamp(math.degrees(body.w) / 0.00875, -32768, 32767)  # L3G4200D digits (sheet §5.3)
        n = opt.gyro_samples
        gyro = bytes([self._frame_id, 3 * n]) + struct.pack("<hhh", 0, 0, raw_z) * n
        self._frame_id = (self._frame_id + n) & 0xFF
        current = bytes([_clamp(abs(l) * 30.0, 0, 255), _clamp(abs(r) * 30.0, 0, 255)])
        subs = [b"\x01\x0f" + core, b"\x03\x03\x00\x00\x00", b"\x04\x07" + struct.pack("<hh", cdeg, rate) + b"\0\0\0",
                b"\x05\x06" + struct.pack("<HHH", *cliff_adc), b"\x06\x02" + current,
                bytes([13, len(gyro)]) + gyro, b"\x10\x10" + bytes(16)]
        if self._pending_extra & 0x01:
            subs.append(b"\x0a\x04" + bytes([opt.hardware_version[2], opt.hardware_version[1],
                                             opt.hardware_version[0], 0]))
        if self._pending_extra & 0x02:
            subs.append(b"\x0b\x04" + bytes([opt.firmware_version[2], opt.firmware_version[1],
                                             opt.firmware_version[0], 0]))
        if self._pending_extra & 0x08:
            subs.append(b"\x13\x0c" + struct.pack("<III", *opt.unique_id))
        self._pending_extra = 0
        if self._pending_gain:
            subs.append(b"\x15\x0d" + struct.pack("<BIII", *self.gains))
            self._pending_gain = False
        return _pack(*subs)

    def poll(self, now: float) -> list[bytes]:
        self._physics(now)
        if self._next_due is None:
            self._next_due = now
        out: list[bytes] = []
        while now >= self._next_due - 1e-9:
            if self.streaming:
                out.append(self.feedback_packet(self._next_due))
            self._next_due += PERIOD
            if len(out) >= 5:  # far behind (a stalled runner): resume the cadence from now
                self._next_due = max(self._next_due, now + PERIOD)
                break
        return out


def make_fake(world: WorldView, config: Any = None) -> KobukiFirmware:
    """The fake base for `world`. `config` may be KobukiFakeOptions or a driver config (ignored: defaults).

    Sets the world body's wheel base to the Kobuki's so its encoder
    geometry matches the real base.
    """
    world.body.wheel_base = WHEEL_BASE
    opts = config if isinstance(config, KobukiFakeOptions) else KobukiFakeOptions()
    return KobukiFirmware(world, opts)
