"""A sans-I/O Pioneer controller (P2OS/AROS/ARCOS server side), written from the protocol sheet.

Fed client bytes and the time, it answers the SYNC handshake, streams a SIP
every SipCycle on the time it is given, moves `world.body`, and reports
odometry from the body's wheel travel (15-bit position wrap), sonar from
`world.raycast`, bumpers from `world.contacts()`. It has the firmware's
watchdog (no packet for 2 s: stop, resume setpoints on the next packet),
acceleration limits, bump-stall, stall bits while it drives into something
(with or without a bumper ring: a robot with no ring, like the simulator's
default P3-DX, reports a collision only by its stall bits), drops
bad-checksum packets and ignores unknown commands. Every decoded command is
recorded in `received` so tests can assert on what a client sent.
Sheet: /work/shared/docs/protocols/p2os.md (sections 3, 4, 5, 7, 8, 9).
"""

from __future__ import annotations

import logging
import math
import struct
from dataclasses import dataclass, field

from fakes.kinematics import WorldView, wrap_angle
from fakes.p2os.robots import ROBOT_TYPES
from fakes.p2os.wire import Command, Deframer, pack, parse_command

log = logging.getLogger(__name__)

BAUD_BY_INDEX = (9600, 19200, 38400, 57600, 115200)  # HOSTBAUD argument (sheet section 1)
NAMES = {0: "PULSE", 1: "OPEN", 2: "CLOSE", 3: "POLLING", 4: "ENABLE", 5: "SETA", 6: "SETV", 7: "SETO",
         8: "MOVE", 9: "ROTATE", 10: "SETRV", 11: "VEL", 12: "HEAD", 13: "DHEAD", 15: "SAY", 18: "CONFIG",
         19: "ENCODER", 21: "RVEL", 22: "DCHEAD", 23: "SETRA", 28: "SONAR", 29: "STOP", 32: "VEL2",
         44: "BUMPSTALL", 50: "HOSTBAUD", 55: "E_STOP", 57: "E_STOP"}
NO_ECHO_MM = 5000  # what MobileSim/AMRISim report for a sonar with no echo (recorded traces)


RECEIVED_KEPT = 10000  # the newest commands kept for tests and fault drills


@dataclass
class FakeP2OSConfig:
    """What the fake robot is and how its FLASH is set."""

    name: str = "fake-pioneer"
    robot_class: str = "Pioneer"
    subclass: str = "p3dx-sh"
    serial: str = "FAKE-0001"
    firmware: str = "ARCOS fake 1.0"
    baud: int = 9600  # HOST port rate at power-up
    battery: float = 12.6  # V
    watchdog: float = 2.0  # s (FLASH Watchdog 2000 ms)
    sip_cycle: float = 0.1  # s
    sonar_cycle: float = 0.04  # s per disc per array (SonarCycle 40 ms)
    trans_vel_max: int = 1000  # mm/s (SETV default)
    rot_vel_max: int = 100  # deg/s (SETRV default)
    trans_accel: int = 300  # mm/s^2 (MobileSim p3dx 0.3 m/s^2)
    trans_decel: int = 600
    rot_accel: int = 100  # deg/s^2
    rot_decel: int = 100
    bumpstall: int = 3  # 0 off, 1 front, 2 rear, 3 both
    front_bumps: int = 5  # segments of the front bumper ring; 0: no ring fitted (AMRISim's p3dx reports 0)
    rear_bumps: int = 5
    answers_sync: bool = True  # False: a device that never answers the handshake


@dataclass(frozen=True)
class Received:
    t: float
    number: int
    name: str
    value: int | None
    text: bytes | None = None


@dataclass
class _Motion:
    trans: str = "vel"  # "vel" or "move"
    rot: str = "vel"  # "vel" or "head"
    v: float = 0.0  # mm/s setpoint
    w: float = 0.0  # deg/s setpoint
    move_left: float = 0.0  # mm still to go for MOVE
    heading: float = 0.0  # rad target for HEAD
    wheels: tuple[float, float] | None = None  # VEL2 (left, right) mm/s


class PioneerFirmware:
    """The controller. `feed(data, now)` takes client bytes; `poll(now)` returns packets to send."""

    def __init__(self, world: WorldView, config: FakeP2OSConfig | None = None) -> None:
        self.world = world
        self.cfg = config or FakeP2OSConfig()
        if self.cfg.subclass not in ROBOT_TYPES:
            raise ValueError(f"fake p2os: unknown subclass {self.cfg.subclass!r}, expected one of "
                             + ", ".join(sorted(ROBOT_TYPES)))
        self.robot = ROBOT_TYPES[self.cfg.subclass]
        self.deframer = Deframer()
        self.received: list[Received] = []
        self.baud = self.cfg.baud
        self.line_baud: int | None = None  # the client's rate, when the link can tell; None = same as ours
        self.silent = False  # test hook: a frozen controller that sends nothing
        self.phase = "sync"  # sync -> synced -> open
        self._expect = 0
        self._out: list[bytes] = []
        self._last_rx: float | None = None
        self._last_poll: float | None = None
        self._next_sip = 0.0
        self._next_sonar = 0.0
        self._sonar_idx = [0, 8]
        self._sonar_new: dict[int, int] = {}
        self._encoder_stream = False
        self._x = self._y = 0.0  # odometry, mm, firmware frame
        self._th = 0.0  # rad
        self._travel = (world.body.left_travel, world.body.right_travel)
        self._v = 0.0  # profile output, mm/s
        self._w = 0.0  # deg/s
        self._stall = False
        self._stall_hold = -math.inf
        self.watchdog_tripped = False
        self.setpoint = (0.0, 0.0)  # (mm/s, deg/s) the servo loop is driving toward, before its ramps
        self._defaults()

    # ---- runner API ----------------------------------------------------
    def feed(self, data: bytes, now: float) -> None:
        if self.line_baud is not None and self.line_baud != self.baud:
            self.deframer.noise += len(data)  # a UART at the wrong rate sees framing errors, nothing else
            return
        for body in self.deframer.feed(data):
            self._last_rx = now
            if self.watchdog_tripped:
                log.info("fake p2os: watchdog cleared by a client packet; resuming setpoints")
                self.watchdog_tripped = False
            self._command(parse_command(body), now)

    def poll(self, now: float) -> list[bytes]:
        dt = 0.0 if self._last_poll is None else max(0.0, now - self._last_poll)
        self._last_poll = now
        self._odometry()
        if self.phase == "open":
            self._control(dt, now)
            self._sonar(now)
            if now >= self._next_sip:
                self._out.append(self._sip())
                if self._encoder_stream:
                    self._out.append(self._encoder_packet())
                self._next_sip += self.cfg.sip_cycle
                if self._next_sip <= now:
                    self._next_sip = now + self.cfg.sip_cycle
        out, self._out = self._out, []
        if self.silent:
            return []
        if self.line_baud is not None and self.line_baud != self.baud:
            return [bytes((b * 37 + 11) & 0xFF for b in p[1::2]) for p in out]  # wrong-rate garble
        return out

    @property
    def motors_enabled(self) -> bool:
        return self._enabled

    @property
    def odometry(self) -> tuple[float, float, float]:
        """The firmware's own pose estimate (mm, mm, rad)."""
        return self._x, self._y, self._th

    def commanded_wheels(self, now: float) -> tuple[float, float]:
        """(v m/s, w rad/s) the firmware is driving the wheels toward now (after its watchdog, before its
        acceleration ramps): what a monitor on the robot's far side checks against the limits."""
        if self.phase != "open":
            return 0.0, 0.0
        v, w = self.setpoint
        return v / 1000.0, math.radians(w)

    def commands(self, name: str) -> list[Received]:
        return [r for r in self.received if r.name == name]

    # ---- session ---------------------------------------------------------
    def _defaults(self) -> None:
        """FLASH defaults: what a CLOSE returns the controller to (sheet section 3.1)."""
        c = self.cfg
        self._enabled = False
        self._sonar_on = False
        self._vmax, self._rvmax = c.trans_vel_max, c.rot_vel_max
        self._acc, self._dec = c.trans_accel, c.trans_decel
        self._racc, self._rdec = c.rot_accel, c.rot_decel
        self._bumpstall = c.bumpstall
        self._m = _Motion()
        self._encoder_stream = False

    def _command(self, cmd: Command, now: float) -> None:
        n = cmd.number
        name = f"SYNC{n}" if self.phase == "sync" and n < 3 else NAMES.get(n, f"#{n}")
        self.received.append(Received(now, n, name, cmd.value, cmd.text))
        if len(self.received) > 2 * RECEIVED_KEPT:  # bounded: a fake may run for hours
            del self.received[:-RECEIVED_KEPT]
        if self.phase != "open":
            self._sync(cmd)
            return
        handler = getattr(self, f"_do_{NAMES.get(n, '').lower()}", None)
        if handler is None:
            log.debug("fake p2os: ignored command %d", n)
            return
        handler(cmd, now)

    def _sync(self, cmd: Command) -> None:
        n = cmd.number
        if not self.cfg.answers_sync:
            return
        if self.phase == "synced" and n == 1:
            self._open()
            return
        if n == 0:
            self.phase, self._expect = "sync", 1
            self._out.append(pack(b"\x00"))
        elif n == 1 and self._expect == 1:
            self._expect = 2
            self._out.append(pack(b"\x01"))
        elif n == 2 and self._expect == 2:
            c = self.cfg
            self._out.append(pack(b"\x02" + b"".join(s.encode("latin-1") + b"\x00"
                                                       for s in (c.name, c.robot_class, c.subclass))))
            self.phase, self._expect = "synced", 0
        else:
            self._expect = 0  # out of order: the next SYNC0 starts again (ARCOS rule, sheet 3.1)

    def _open(self) -> None:
        self.phase = "open"
        self._defaults()
        self._sonar_on = True  # ARIA assumes sonar on after OPEN (sheet checklist 4)
        self._next_sip = self._last_poll or 0.0
        log.info("fake p2os: client opened the session")

    def _do_close(self, cmd: Command, now: float) -> None:
        self.phase, self._expect = "sync", 0
        self._defaults()
        self._hold()
        log.info("fake p2os: client closed the session")

    def _do_pulse(self, cmd: Command, now: float) -> None:
        pass

    def _do_open(self, cmd: Command, now: float) -> None:
        pass

    # ---- motion commands -------------------------------------------------
    def _arg(self, cmd: Command, default: int = 0) -> int:
        return default if cmd.value is None else cmd.value

    def _do_enable(self, cmd: Command, now: float) -> None:
        self._enabled = self._arg(cmd) != 0
        if not self._enabled:
            self._m = _Motion()

    def _do_vel(self, cmd: Command, now: float) -> None:
        self._m.trans, self._m.v, self._m.wheels = "vel", float(self._arg(cmd)), None

    def _do_rvel(self, cmd: Command, now: float) -> None:
        self._m.rot, self._m.w, self._m.wheels = "vel", float(self._arg(cmd)), None

    _do_rotate = _do_rvel

    def _do_vel2(self, cmd: Command, now: float) -> None:
        raw = self._arg(cmd) & 0xFFFF  # either sign encoding: take the value modulo 2^16 (sheet 2.5)
        right = struct.unpack("b", bytes([raw & 0xFF]))[0]
        left = struct.unpack("b", bytes([raw >> 8]))[0]
        d = self.robot.vel2_mm_s
        self._m = _Motion(wheels=(left * d, right * d))

    def _do_move(self, cmd: Command, now: float) -> None:
        self._m.trans, self._m.move_left, self._m.wheels = "move", float(self._arg(cmd)), None

    def _do_head(self, cmd: Command, now: float) -> None:
        self._m.rot, self._m.heading, self._m.wheels = "head", math.radians(self._arg(cmd)), None

    def _do_dhead(self, cmd: Command, now: float) -> None:
        self._m.rot, self._m.heading, self._m.wheels = "head", self._th + math.radians(self._arg(cmd)), None

    def _do_dchead(self, cmd: Command, now: float) -> None:
        base = self._m.heading if self._m.rot == "head" else self._th
        self._m.rot, self._m.heading, self._m.wheels = "head", base + math.radians(self._arg(cmd)), None

    def _do_stop(self, cmd: Command, now: float) -> None:
        self._m = _Motion()

    def _do_e_stop(self, cmd: Command, now: float) -> None:
        self._m = _Motion()
        self._v = self._w = 0.0
        self.world.body.command(0.0, 0.0)
        self.world.body.v = self.world.body.w = 0.0  # overrides deceleration (sheet section 7)

    def _do_setv(self, cmd: Command, now: float) -> None:
        self._vmax = min(abs(self._arg(cmd, self._vmax)), self.robot.top_mm_s)

    def _do_setrv(self, cmd: Command, now: float) -> None:
        self._rvmax = min(abs(self._arg(cmd, self._rvmax)), self.robot.top_deg_s)

    def _do_seta(self, cmd: Command, now: float) -> None:
        a = self._arg(cmd)
        if a > 0:
            self._acc = a
        elif a < 0:
            self._dec = -a

    def _do_setra(self, cmd: Command, now: float) -> None:
        a = self._arg(cmd)
        if a > 0:
            self._racc = a
        elif a < 0:
            self._rdec = -a

    def _do_seto(self, cmd: Command, now: float) -> None:
        self._x = self._y = self._th = 0.0

    def _do_sonar(self, cmd: Command, now: float) -> None:
        self._sonar_on = self._arg(cmd, 1) != 0
        self._sonar_new.clear()

    def _do_bumpstall(self, cmd: Command, now: float) -> None:
        self._bumpstall = self._arg(cmd) & 3

    def _do_encoder(self, cmd: Command, now: float) -> None:
        n = self._arg(cmd)
        self._encoder_stream = n >= 2
        if n == 1:
            self._out.append(self._encoder_packet())

    def _do_config(self, cmd: Command, now: float) -> None:
        self._out.append(self._config_packet())

    def _do_hostbaud(self, cmd: Command, now: float) -> None:
        idx = self._arg(cmd)
        if 0 <= idx < len(BAUD_BY_INDEX):
            self.baud = BAUD_BY_INDEX[idx]  # takes effect at once, no reply (sheet 1.1)

    # ---- the servo loop --------------------------------------------------
    def _hold(self) -> None:
        self._v = self._w = 0.0
        self.world.body.command(0.0, 0.0)

    def _control(self, dt: float, now: float) -> None:
        m, body = self._m, self.world.body
        if self._last_rx is not None and now - self._last_rx > self.cfg.watchdog and not self.watchdog_tripped:
            log.warning("fake p2os: no client packet for %.1f s; watchdog stops the robot", now - self._last_rx)
            self.watchdog_tripped = True
        if not self._enabled or self.watchdog_tripped:
            want_v = want_w = 0.0
        elif m.wheels is not None:
            left, right = m.wheels
            want_v = (left + right) / 2.0
            want_w = math.degrees((right - left) / 2.0 * self.robot.diff)
        else:
            want_v = m.v if m.trans == "vel" else self._move_speed(m.move_left)
            want_w = m.w if m.rot == "vel" else self._head_speed(wrap_angle(m.heading - self._th))
        want_v = max(-self._vmax, min(self._vmax, want_v))
        want_w = max(-self._rvmax, min(self._rvmax, want_w))
        # bump-stall: bumper contact in the direction of travel stops translation at once (sheet 8.3);
        # only a fitted ring can sense it
        contacts = self.world.contacts()
        front = any(abs(wrap_angle(b)) < math.pi / 2 for b in contacts)
        rear = any(abs(wrap_angle(b)) >= math.pi / 2 for b in contacts)
        bumped = (front and want_v > 0 and self._bumpstall & 1 and self.cfg.front_bumps > 0) or \
                 (rear and want_v < 0 and self._bumpstall & 2 and self.cfg.rear_bumps > 0)
        # pushing against something: the wheels are driven but cannot turn, so the motors stall
        # (sheet 8.3: PWM above StallVal with the wheel not turning; MobileSim sets both stall bits
        # while the robot tries to translate into an obstacle)
        pushing = (want_v > 0 and (front or getattr(body, "blocked", False))) or \
                  (want_v < 0 and (rear or getattr(body, "blocked_rear", False)))
        if bumped:
            m.trans, m.v, m.wheels = "vel", 0.0, None
            want_v = 0.0
            self._v = 0.0
            body.v = 0.0
            self._stall_hold = now + self.cfg.sip_cycle  # the next SIP still says why it stopped
        self._stall = bool(bumped) or bool(pushing) or now < self._stall_hold
        self.setpoint = (want_v, want_w)
        self._v = _ramp(self._v, want_v, self._acc, self._dec, dt)
        self._w = _ramp(self._w, want_w, self._racc, self._rdec, dt)
        if m.trans == "move" and m.wheels is None:
            m.move_left -= self._v * dt
            if abs(m.move_left) < 1.0:
                m.trans, m.v, m.move_left = "vel", 0.0, 0.0
        body.command(self._v / 1000.0, math.radians(self._w))

    def _move_speed(self, left: float) -> float:
        v = min(self._vmax, math.sqrt(2.0 * self._dec * abs(left)))
        return math.copysign(v, left)

    def _head_speed(self, err: float) -> float:
        e = math.degrees(err)
        if abs(e) < 0.5:
            return 0.0
        return math.copysign(min(self._rvmax, math.sqrt(2.0 * self._rdec * abs(e))), e)

    def _odometry(self) -> None:
        """Dead-reckon from the body's wheel travel, as the controller does from its encoders."""
        body = self.world.body
        l0, r0 = self._travel
        dl, dr = (body.left_travel - l0) * 1000.0, (body.right_travel - r0) * 1000.0
        self._travel = (body.left_travel, body.right_travel)
        ds = (dl + dr) / 2.0
        dth = (dr - dl) / (body.wheel_base * 1000.0)
        mid = self._th + dth / 2.0
        self._x += ds * math.cos(mid)
        self._y += ds * math.sin(mid)
        self._th = wrap_angle(self._th + dth)

    def _sonar(self, now: float) -> None:
        if not self._sonar_on:
            return
        if now < self._next_sonar:
            return
        self._next_sonar = max(self._next_sonar + self.cfg.sonar_cycle, now)
        body = self.world.body
        ring = self.robot.ring
        for arr in (0, 1):
            i = self._sonar_idx[arr]
            self._sonar_idx[arr] = arr * 8 + (i - arr * 8 + 1) % 8
            if i >= len(ring):
                continue
            px, py, th = ring[i]
            c, s = math.cos(body.theta), math.sin(body.theta)
            wx = body.x + (c * px - s * py) / 1000.0
            wy = body.y + (s * px + c * py) / 1000.0
            d = self.world.raycast(wx, wy, body.theta + math.radians(th), NO_ECHO_MM / 1000.0)
            mm = NO_ECHO_MM if d is None else min(NO_ECHO_MM, d * 1000.0)
            self._sonar_new[i] = int(round(mm / self.robot.mm_per_range_unit))

    # ---- packets ---------------------------------------------------------
    def _sip(self) -> bytes:
        r, body = self.robot, self.world.body
        xpos = int(round(self._x / r.mm_per_pos_unit)) & 0x7FFF
        ypos = int(round(self._y / r.mm_per_pos_unit)) & 0x7FFF
        th = int(round(self._th / r.rad_per_th_unit))
        th = (th + 2048) % 4096 - 2048
        v_mm, w = body.v * 1000.0, body.w
        rvel = int(round((v_mm + w / r.diff) / r.mm_s_per_vel_unit))
        lvel = int(round((v_mm - w / r.diff) / r.mm_s_per_vel_unit))
        bits = 0
        if self._stall:
            bits |= 0x0001 | 0x0100  # both wheels, as MobileSim reports a collision (sheet 8.3)
        for b in self.world.contacts():
            b = wrap_angle(b)
            if abs(b) < math.pi / 2:  # front ring, segment 1 at the left (+90 deg) .. n at the right
                n = min(7, self.cfg.front_bumps)  # bits 9..15: at most 7 segments (sheet 5.1)
                if n > 0:  # no ring fitted: nothing to press
                    seg = max(0, min(n - 1, int((math.pi / 2 - b) / math.pi * n)))
                    bits |= 1 << (9 + seg)
            else:  # rear ring, segment 1 at the right rear .. n at the left rear
                n = min(7, self.cfg.rear_bumps)  # bits 1..7
                if n > 0:
                    rb = wrap_angle(b - math.pi)
                    seg = min(n - 1, max(0, int((math.pi / 2 - rb) / math.pi * n)))
                    bits |= 1 << (1 + seg)
        flags = (1 if self._enabled else 0) | ((0b11 << 1) if self._sonar_on else 0)
        control = int(round((self._m.heading if self._m.rot == "head" else self._th) / r.rad_per_th_unit))
        control = (control + 2048) % 4096 - 2048
        sonars = sorted(self._sonar_new.items())[:16]
        self._sonar_new.clear()
        volts = int(round(self.cfg.battery * 10))
        moving = abs(body.v) > 1e-4 or abs(body.w) > 1e-4
        data = struct.pack("<BHHhhhBHhHBB", 0x33 if moving else 0x32, xpos, ypos, th, _s16(lvel), _s16(rvel),
                           min(255, volts), bits, control, flags, 0, len(sonars))
        data += b"".join(struct.pack("<BH", i, min(0xFFFF, rng)) for i, rng in sonars)
        rotvel = _s16(int(round(math.degrees(body.w) * 10)))
        data += struct.pack("<BBBBBHBhHhbB", 0, 0, 0, 0xFF, 0, volts, 0, rotvel, 0, 0, -127, 0)
        return pack(data)

    def _encoder_packet(self) -> bytes:
        r, body = self.robot, self.world.body
        left = int(round(body.left_travel * 1000.0 / r.mm_per_pos_unit))
        right = int(round(body.right_travel * 1000.0 / r.mm_per_pos_unit))
        wrap = lambda v: (v + 2 ** 31) % 2 ** 32 - 2 ** 31  # noqa: E731 - s32 counters wrap
        return pack(struct.pack("<Bii", 0x90, wrap(left), wrap(right)))

    def _config_packet(self) -> bytes:
        """CONFIGpac (sheet section 5.2), up to the firmware version string."""
        c, r = self.cfg, self.robot
        z = lambda s: s.encode("latin-1") + b"\x00"  # noqa: E731
        idx = BAUD_BY_INDEX.index(self.baud) if self.baud in BAUD_BY_INDEX else 0
        d = bytearray(b"\x20")
        d += z(c.robot_class) + z(c.subclass) + z(c.serial) + b"\x00"
        d += struct.pack("<HHHHH", r.top_deg_s, r.top_mm_s, 300, 1000, 400)
        d += z(c.name)
        d += struct.pack("<BBBHHBHHHBHHHHHHHHHHHHHHHH", int(c.sip_cycle * 1000), idx, 0, 0, 1, 1, 110, 0,
                         int(c.watchdog * 1000), 0, 0, 0, 0, 0, self._rvmax, self._vmax, self._racc, self._rdec,
                         0, 0, 0, self._acc, self._dec, 0, 0, 0)
        d += struct.pack("<BBBBBBhBBHH", c.front_bumps, c.rear_bumps, 1, int(c.sonar_cycle * 1000), 1, 0, 0, 0,
                         0, 0, 110)
        d += z(c.firmware)
        return pack(bytes(d))


def _s16(v: int) -> int:
    return max(-32768, min(32767, v))


def _ramp(cur: float, want: float, acc: float, dec: float, dt: float) -> float:
    """Move `cur` toward `want`, speeding up at `acc` and slowing down at `dec` (units/s^2)."""
    if dt <= 0.0:
        return cur
    speeding_up = abs(want) > abs(cur) and (cur == 0.0 or (want > 0) == (cur > 0))
    step = (acc if speeding_up else dec) * dt
    if want > cur:
        return min(want, cur + step)
    return max(want, cur - step)


def make_fake(world: WorldView, config: object = None) -> PioneerFirmware:
    """The firmware core the runners (fakes.runner) and the simulation attach to a pty or socket.

    `config` is a FakeP2OSConfig, or the robot's `base:` section (type "p2os"):
    then the fake plays the model that section forces (p3dx-sh if none) at its
    baud rate, so `fake: true` gives the driver the robot it expects.
    """
    if config is None or isinstance(config, FakeP2OSConfig):
        return PioneerFirmware(world, config)
    model = (getattr(config, "model", "") or "p3dx-sh").lower()
    if model not in ROBOT_TYPES:
        log.warning("fake p2os: no fake for model %r; playing p3dx-sh", model)
        model = "p3dx-sh"
    return PioneerFirmware(world, FakeP2OSConfig(subclass=model, baud=int(getattr(config, "baud", 9600))))
