"""The P2OS protocol as a sans-I/O session: bytes and time in, events and bytes out.

Everything the protocol decides lives here, nothing that waits or touches a
port (docs/design.md, "Drivers"): the SYNC0/1/2 handshake with baud
fall-back and the "robot still open from a crashed client" recovery, the
session set-up (OPEN, CONFIG, SONAR, SETA/SETRA, ENCODER, SETO, ENABLE),
the keep-alive (a PULSE, or the last motion command re-sent, so the
firmware's watchdog stays quiet), and the host-side watchdogs: no SIP for
`stale_after` stops the base, for `lost_after` the base is lost (then a
re-handshake with back-off when `reconnect` is set), no `command()` for
`command_timeout` stops it. A runner (drivers.runner) feeds it and sends
what `poll()` returns; the driver turns events into SI units and state.

Commands are taken in the protocol's own units (mm/s and deg/s for
VEL/RVEL, the VEL2 wheel bytes): converting from m/s and rad/s needs the
robot's parameter set, which is the driver's business.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

from core.errors import DeviceError, DeviceTimeout, ProtocolError
from drivers.line_noise import NoiseReport
from drivers.p2os.codec import (SIP_TYPES, Cmd, Packet, PacketType, Parser, Sip, decode_config, decode_encoder,
                                decode_sip, decode_sync2, encode, encode_vel2)
from drivers.p2os.config import P2OSConfig

log = logging.getLogger(__name__)

FALLBACK_ORDER = (9600, 38400, 19200, 115200, 57600)  # Player/ROS p2os order (sheet section 1.1)
CLOSE_SETTLE = 0.4  # s to wait after CLOSE before re-syncing (Player/ROS, sheet section 3.1)
PARTIAL_TIMEOUT = 0.1  # s of silence after which a half packet is dropped (ARIA-RCV, sheet 8.1)
_LEFT_OPEN = set(SIP_TYPES) | {PacketType.CONFIG, PacketType.ENCODER}


# ---- events ------------------------------------------------------------------------

@dataclass(frozen=True)
class SetBaud:
    """Switch the line to `baud` (and drop what is buffered) before the next handshake attempt."""
    baud: int


@dataclass(frozen=True)
class Connected:
    """SYNC2 answered: who the robot says it is, and the rate that worked (None on TCP)."""
    identity: dict[str, str]
    baud: int | None


@dataclass(frozen=True)
class RobotConfig:
    """The CONFIG packet, decoded by the sheet's field names."""
    fields: dict[str, Any]


@dataclass(frozen=True)
class SipReceived:
    sip: Sip


@dataclass(frozen=True)
class Encoders:
    left: int
    right: int


@dataclass(frozen=True)
class Ready:
    """A SIP arrived after ENABLE: the session is open and the motors are on."""


@dataclass(frozen=True)
class Stale:
    """No SIP for `age` s (> stale_after): a stop was sent."""
    age: float


@dataclass(frozen=True)
class Resumed:
    """SIPs came back after `age` s."""
    age: float


@dataclass(frozen=True)
class Lost:
    """The base is lost (`error` says why); `retry_at` is when the re-handshake starts (None: no reconnect)."""
    error: DeviceError
    retry_at: float | None


@dataclass(frozen=True)
class Failed:
    """The handshake or set-up failed for good (only when opening; reconnects retry with back-off)."""
    error: DeviceError


# ---- the session -------------------------------------------------------------------

@dataclass
class _Try:
    rate: int = 0  # index into the baud plan
    attempt: int = 0  # SYNC0 attempts made at this rate
    step: int = 0  # the SYNC step whose reply is awaited
    deadline: float = 0.0


@dataclass
class P2OSSession:
    """One connection's protocol state; `name`/`url` only label messages."""

    config: P2OSConfig
    name: str = "p2os"
    url: str = ""
    serial: bool = True  # a serial line has a baud rate to find; TCP (MobileSim) has not
    reconnecting: bool = False  # a re-handshake after a loss: failures retry with back-off instead of failing
    parser: Parser = field(default_factory=Parser)

    def __post_init__(self) -> None:
        cfg = self.config
        self.noise = NoiseReport(self.name, log)  # garbage skipped while open, once per burst
        self.phase = "sync"  # sync, switch, settle, config, enable, open, lost, failed, closed
        self.plan: list[int | None] = ([cfg.baud] + ([b for b in FALLBACK_ORDER if b != cfg.baud]
                                                     if cfg.baud_fallback else [])) if self.serial else [None]
        self.identity: dict[str, str] = {}
        self.baud: int | None = None
        self._try = _Try()
        self._events: list[Any] = []
        self._out = bytearray()
        self._started = False
        self._reconnecting = self.reconnecting
        self._backoff = cfg.reconnect_backoff
        self._retry_at: float | None = None
        self._deadline = 0.0  # of the current set-up phase (config, enable, settle)
        self._enable_queued = False
        self._got_config = False
        self.stale = False
        self.last_sip = 0.0
        self.last_rx = 0.0
        self.last_tx = 0.0
        self.last_command: float | None = None
        self.moving = False  # the last motion command asked for motion
        self._motion = b""  # the last motion command, re-sent as the keep-alive while moving

    # ---- what the runner calls -------------------------------------------------
    def feed(self, data: bytes, now: float) -> list[Any]:
        if not self._started:
            self._started = True
            self.last_rx = self.last_sip = self.last_tx = now
            self._start_rate(now)
        if data:
            self.last_rx = now
            parser = self.parser  # _packet may start a new one
            before = parser.skipped
            for p in parser.feed(data):
                self._packet(p, now)
            if self.phase == "open":  # while handshaking, a wrong baud rate's bytes are expected
                self.noise.skipped(parser.skipped - before, now)
        elif self.parser.pending and now - self.last_rx > PARTIAL_TIMEOUT:
            n = self.parser.discard_partial()
            log.debug("%s: dropped %d bytes of a packet that never finished", self.name, n)
        self.noise.poll(now)
        self._timers(now)
        events, self._events = self._events, []
        return events

    def poll(self, now: float) -> bytes:
        if self.phase == "open" and now - self.last_tx >= self.config.pulse_interval and not self._out:
            self._out += self._motion if self.moving else encode(Cmd.PULSE)  # ARIA re-sends VEL/RVEL
        if not self._out:
            return b""
        out, self._out = bytes(self._out), bytearray()
        self.last_tx = now
        if self.phase == "enable" and not self._enable_queued:
            self._enable_queued = True  # ENABLE is on its way: the next SIP means the motors are on
        return out

    @property
    def next_deadline(self) -> float | None:
        cfg, ph = self.config, self.phase
        if self._out or not self._started:
            return 0.0  # something to send (or to start): now
        if ph == "switch":
            return 0.0  # the CLOSE is out: change the rate now
        if ph == "sync":
            return self._try.deadline
        if ph in ("settle", "config", "enable"):
            return self._deadline
        if ph == "open":
            due = [self.last_tx + cfg.pulse_interval, self.last_sip + cfg.lost_after]
            if not self.stale:
                due.append(self.last_sip + cfg.stale_after)
            if self.moving and cfg.command_timeout and self.last_command is not None:
                due.append(self.last_command + cfg.command_timeout)
            if self.parser.pending:
                due.append(self.last_rx + PARTIAL_TIMEOUT)
            return min(due)
        if ph == "lost":
            return self._retry_at
        return None

    # ---- what the driver calls (with the runner's lock held) ----------------------
    @property
    def is_open(self) -> bool:
        return self.phase == "open"

    @property
    def lost(self) -> bool:
        """Lost, or re-handshaking after a loss."""
        return self.phase == "lost" or (self._reconnecting and self.phase != "open")

    def command(self, a: int, b: int, now: float) -> bytes:
        """A motion command in protocol units (VEL mm/s + RVEL deg/s, or VEL2 wheel bytes); the bytes to send.

        Before the session is open, while lost, or while SIPs are stale it is a
        stop: never drive blind.
        """
        self.last_command = now
        if self.phase != "open":
            return b""
        if self.stale:
            a = b = 0
        self._motion = self._encode_motion(a, b)
        self.moving = (a, b) != (0, 0)
        self.last_tx = now
        return self._motion

    def stop_bytes(self) -> bytes:
        """The stop command, and the session notes it; b"" when there is no open session to stop.

        Safe without the runner's lock (it only replaces values), so stop() never waits for a handler.
        """
        if self.phase != "open":
            return b""
        self.moving = False
        self._motion = self._encode_motion(0, 0)
        return self._motion

    def note_sent(self, now: float) -> None:
        """Bytes the driver sent itself (a stop, a tune) count as traffic for the keep-alive."""
        self.last_tx = now

    def close_bytes(self) -> bytes:
        """CLOSE, so the robot stops and drops back to waiting for a SYNC; the session is over."""
        was = self.phase
        self.phase = "closed"
        self.moving = False
        return encode(Cmd.CLOSE) if was not in ("failed", "closed") else b""

    # ---- protocol ------------------------------------------------------------
    def _encode_motion(self, a: int, b: int) -> bytes:
        if self.config.drive_command == "vel2":
            return encode_vel2(max(-128, min(127, a)), max(-128, min(127, b)))
        return encode(Cmd.VEL, a) + encode(Cmd.RVEL, b)

    def _emit(self, event: Any) -> None:
        self._events.append(event)

    def _start_rate(self, now: float) -> None:
        baud = self.plan[self._try.rate]
        if baud is not None:
            self._emit(SetBaud(baud))
        self.parser = Parser()
        self._try.attempt = 0
        self._sync0(now)

    def _sync0(self, now: float) -> None:
        self.phase = "sync"
        self._try.attempt += 1
        self._try.step = 0
        self._try.deadline = now + self.config.sync_timeout
        self._out += encode(Cmd.SYNC0)

    def _attempt_failed(self, now: float) -> None:
        """This SYNC attempt got no (good) answer: the next attempt, the next rate, or give up."""
        cfg, t = self.config, self._try
        if t.attempt < cfg.sync_tries:
            self._sync0(now)
            return
        baud = self.plan[t.rate]
        if t.rate + 1 < len(self.plan):
            if baud is not None:
                self._out += encode(Cmd.CLOSE)  # dislodge a robot left open at this rate
            t.rate += 1
            self.phase = "switch"  # the CLOSE goes out at this rate before the line changes
            return
        if baud is not None and len(self.plan) > 1:
            self._out += encode(Cmd.CLOSE)
        rates = ", ".join(str(b) for b in self.plan if b) or "TCP"
        self._give_up(DeviceTimeout(
            f"{self.name}: no answer to the P2OS handshake on {self.url} (tried {rates}, {cfg.sync_tries}x each); "
            "check the robot is powered on, the cable is in the controller's HOST/SERIAL port, the port name is "
            "right and no other program (ARIA, Player, MobileSim) holds the robot"), now)

    def _give_up(self, err: DeviceError, now: float) -> None:
        if self._reconnecting:
            self._backoff = min(self._backoff * 2.0, self.config.reconnect_backoff_max)
            self._retry_at = now + self._backoff
            self.phase = "lost"
            log.warning("%s: reconnect failed (%s); next try in %.1f s", self.name, err, self._backoff)
            return
        self.phase = "failed"
        self._emit(Failed(err))

    def _packet(self, p: Packet, now: float) -> None:
        ph = self.phase
        if ph == "sync":
            self._sync_reply(p, now)
        elif ph in ("settle", "switch", "lost", "failed", "closed"):
            return  # draining, or nobody is listening
        else:
            self._session_packet(p, now)

    def _sync_reply(self, p: Packet, now: float) -> None:
        t = self._try
        if p.type == t.step:
            if t.step == 2:
                name, cls, sub = decode_sync2(p)
                self.identity = {"name": name, "class": cls, "subclass": sub}
                self.baud = self.plan[t.rate]
                log.info("%s: connected to %r (%s %s) on %s%s", self.name, name, cls, sub, self.url,
                         f" at {self.baud} baud" if self.baud else "")
                self._emit(Connected(dict(self.identity), self.baud))
                self._open_session(now)
                return
            t.step += 1
            t.deadline = now + self.config.sync_timeout
            self._out += encode(t.step)
            return
        if p.type in _LEFT_OPEN:
            log.info("%s: robot on %s is still open from an earlier session; closing it and re-syncing",
                     self.name, self.url)
            self._out += encode(Cmd.CLOSE)
            self.phase = "settle"
            self._deadline = now + CLOSE_SETTLE
            return
        log.debug("%s: reply type %#x to SYNC%d; restarting the handshake", self.name, p.type, t.step)
        self.parser = Parser()  # drop the rest of this chunk too
        self._attempt_failed(now)

    def _open_session(self, now: float) -> None:
        cfg = self.config
        self.last_sip = self.last_rx = now
        self._got_config = False
        self._enable_queued = False
        self._out += encode(Cmd.OPEN) + encode(Cmd.PULSE)
        if cfg.request_config:
            self._out += encode(Cmd.CONFIG, 1)
            self.phase = "config"
            self._deadline = now + cfg.config_timeout
        else:
            self._set_up(now)

    def _set_up(self, now: float) -> None:
        cfg = self.config
        if cfg.request_config and not self._got_config:
            log.info("%s: no CONFIG reply within %.1f s; using the model's defaults", self.name, cfg.config_timeout)
        cmds = [encode(Cmd.SONAR, 1 if cfg.sonar else 0)]
        if cfg.accel:
            mm = round(cfg.accel * 1000)
            cmds += [encode(Cmd.SETA, mm), encode(Cmd.SETA, -mm)]  # + accel, - decel (sheet section 4)
        if cfg.angular_accel:
            deg = max(1, round(math.degrees(cfg.angular_accel)))
            cmds += [encode(Cmd.SETRA, deg), encode(Cmd.SETRA, -deg)]
        if cfg.encoders:
            cmds.append(encode(Cmd.ENCODER, 2))
        if cfg.reset_odometry:
            cmds.append(encode(Cmd.SETO))
        cmds.append(encode(Cmd.ENABLE, 1))
        for c in cmds:
            self._out += c
        self.phase = "enable"
        self._enable_queued = False
        self._deadline = now + cfg.lost_after

    def _session_packet(self, p: Packet, now: float) -> None:
        if p.type in SIP_TYPES:
            try:
                sip = decode_sip(p)
            except ProtocolError as exc:
                log.warning("%s: %s; skipped", self.name, exc)
                return
            self._emit(SipReceived(sip))
            if self.stale:
                log.info("%s: SIPs resumed after %.2f s", self.name, now - self.last_sip)
                self._emit(Resumed(now - self.last_sip))
                self.stale = False
            self.last_sip = now
            if self.phase == "enable" and self._enable_queued:
                self._ready(now)
        elif p.type == PacketType.CONFIG:
            fields = decode_config(p)
            log.debug("%s: CONFIG %s", self.name, fields)
            self._emit(RobotConfig(fields))
            if self.phase == "config":
                self._got_config = True
                self._set_up(now)
        elif p.type == PacketType.ENCODER:
            try:
                self._emit(Encoders(*decode_encoder(p)))
            except ProtocolError as exc:
                log.warning("%s: %s; skipped", self.name, exc)
        elif p.type in (0xFE, 0xFF):
            log.error("%s: the controller on %s reset itself", self.name, self.url)
            self._go_lost(DeviceError(f"{self.name}: the controller on {self.url} reset (packet {p.type:#x}); "
                                      "check its power supply"), now)
        else:
            log.debug("%s: ignored packet type %#x (%d bytes)", self.name, p.type, len(p.data))

    def _ready(self, now: float) -> None:
        self.phase = "open"
        self.stale = False
        self.moving = False
        self._motion = self._encode_motion(0, 0)
        if self._reconnecting:
            log.info("%s: reconnected", self.name)
        self._reconnecting = False
        self._backoff = self.config.reconnect_backoff
        self._emit(Ready())

    def _go_lost(self, err: DeviceError, now: float) -> None:
        # reconnecting: the loop has reported the silence once already (INFO here); not: this is the end, an error
        log.log(logging.INFO if self.config.reconnect else logging.ERROR, "%s", err)
        if self.phase == "open":
            self._out += self._encode_motion(0, 0)
        self.moving = False
        self.stale = False
        self.phase = "lost"
        if self.config.reconnect:
            self._reconnecting = True
            self._retry_at = now + self._backoff
            log.info("%s: reconnecting in %.1f s", self.name, self._backoff)
        else:
            self._retry_at = None
        self._emit(Lost(err, self._retry_at))

    def _timers(self, now: float) -> None:
        cfg, ph = self.config, self.phase
        if ph == "switch" and not self._out:
            self._start_rate(now)  # the CLOSE at the old rate has been handed over
        elif ph == "sync" and now >= self._try.deadline:
            self._attempt_failed(now)
        elif ph == "settle" and now >= self._deadline:
            self.parser = Parser()
            self._attempt_failed(now)
        elif ph == "config" and now >= self._deadline:
            self._set_up(now)
        elif ph == "enable" and now >= self._deadline:
            self._give_up(DeviceTimeout(
                f"{self.name}: {self.url} answered the handshake but sent no SIP within {cfg.lost_after:.1f} s "
                "of OPEN; is it a P2OS controller?"), now)
        elif ph == "lost" and self._retry_at is not None and now >= self._retry_at:
            log.info("%s: trying to reconnect to %s", self.name, self.url)
            self._retry_at = None
            self._try = _Try()
            self._start_rate(now)
        elif ph == "open":
            self._watchdogs(now)

    def _watchdogs(self, now: float) -> None:
        cfg = self.config
        if (cfg.command_timeout and self.moving and self.last_command is not None
                and now - self.last_command > cfg.command_timeout):
            log.warning("%s: no drive() for %.2f s; stopping the base", self.name, now - self.last_command)
            self.moving = False
            self._motion = self._encode_motion(0, 0)
            self._out += self._motion
        age = now - self.last_sip
        if age > cfg.lost_after:
            self._go_lost(DeviceTimeout(
                f"{self.name}: no SIP from {self.url} for {age:.1f} s; the robot stopped reporting "
                "(cable, power or a crashed controller?)"), now)
        elif age > cfg.stale_after and not self.stale:
            log.info("%s: no SIP from %s for %.2f s; stopping the base until it reports again",
                     self.name, self.url, age)  # INFO: the loop reports a silent base once (SafetyStop naming it), docs/readme/reliability.md
            self.stale = True
            self.moving = False
            self._motion = self._encode_motion(0, 0)
            self._out += self._motion
            self._emit(Stale(age))
