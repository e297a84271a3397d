"""The Pioneer base driver: handshake with baud fall-back, session set-up, keep-alive, watchdogs, reconnect.

One protocol core, two ways to run it (docs/design.md, "Time and I/O"):
REAL mode (no `pump`) starts a reader thread that blocks on the port with a
short timeout and does all the bookkeeping; LOCKSTEP mode (a `pump` given)
has no threads: waits call `pump()` and the simulation runner calls
`poll(now)` once per step. drive()/stop() write at once in both.

Safety: a SIP gap longer than `stale_after` commands a stop; one longer than
`lost_after` marks the base lost (drive() raises DeviceTimeout, or a
reconnect with back-off starts when the config asks); a dead port is
recorded and re-raised; a caller that stops calling drive() for
`command_timeout` gets the base stopped, because our own PULSEs would
otherwise keep the firmware's watchdog from ever firing.
"""

from __future__ import annotations

import logging
import math
import threading
from typing import Any, Callable

from drivers.clock import Clock
from drivers.errors import DeviceClosed, DeviceError, DeviceTimeout, PortError, ProtocolError
from drivers.interfaces import DriveBase, Speaker
from drivers.p2os.codec import (SIP_TYPES, Cmd, Packet, PacketType, decode_config, decode_encoder, decode_sip,
                                encode, encode_vel2)
from drivers.p2os.config import P2OSConfig
from drivers.p2os.link import PacketLink
from drivers.p2os.models import MODELS, PioneerModel, model_for
from drivers.p2os.state import StateTracker
from drivers.transport import Port, open_port
from drivers.types import BaseState, DeviceInfo, DriveLimits

log = logging.getLogger(__name__)

PARTIAL_TIMEOUT = 0.1  # s of silence after which a half packet is dropped (ARIA-RCV, sheet 8.1)
# CONFIG fields worth a line in `robot check`
_CHECK_FIELDS = ("watchdog", "sip_cycle", "trans_vel_top", "rot_vel_top", "front_bumps", "rear_bumps",
                 "host_baud", "autobaud")
READ_TIMEOUT = 0.05  # s, reader thread's longest block, so close() and watchdogs stay prompt


class P2OS(DriveBase, Speaker):
    """A Pioneer 2/3 base (or MobileSim / AMRISim / the fake) as a DriveBase."""

    name = "p2os"

    def __init__(self, config: P2OSConfig, clock: Clock, port: Port | None = None,
                 pump: Callable[[], None] | None = None, name: str | None = None) -> None:
        super().__init__(name)
        self.config = config
        self.clock = clock
        self._port_in = port
        self._pump = pump
        self._port: Port | None = None
        self._owns_port = False
        self._link: PacketLink | None = None
        self._lock = threading.RLock()
        self._state = BaseState(timestamp=clock.now(), motors_enabled=False)
        self._tracker: StateTracker | None = None
        self._model: PioneerModel = MODELS["p3dx-sh"]
        self._identity: dict[str, str] = {}
        self._robot_config: dict[str, Any] = {}
        self._encoders: tuple[int, int] | None = None
        self._baud = config.baud
        self._error: BaseException | None = None
        self._now = clock.now()
        self._last_sip = self._now
        self._last_bytes = self._now
        self._last_drive: float | None = None
        self._cmd = (0.0, 0.0)
        self._stale = False
        self._lost = False
        self._next_reconnect = 0.0
        self._backoff = config.reconnect_backoff
        self._thread: threading.Thread | None = None
        self._stop_evt = threading.Event()
        self._limits = DriveLimits(max_v=config.max_speed, max_w=config.max_turn_rate)

    # ---- public API --------------------------------------------------------
    @property
    def url(self) -> str:
        return self._port.url if self._port is not None else (self._port_in.url if self._port_in else self.config.port)

    @property
    def info(self) -> DeviceInfo:
        ident = self.identity()
        return DeviceInfo(kind="p2os", model=f"{ident['class']} {ident['subclass']}".strip(),
                          firmware=ident["firmware"], serial=ident["serial"], port=self.url,
                          details={**ident, **{k: self._robot_config[k] for k in _CHECK_FIELDS
                                               if k in self._robot_config}})

    @property
    def robot_config(self) -> dict[str, Any]:
        """Every field of the robot's CONFIG packet (empty if it sent none), by the sheet's names."""
        return dict(self._robot_config)

    def identity(self) -> dict[str, str]:
        """What the robot said it is (SYNC2 name/class/subclass, CONFIG firmware/serial), for `robot check`."""
        return {"name": self._identity.get("name", ""), "class": self._identity.get("class", ""),
                "subclass": self._identity.get("subclass", ""),
                "firmware": str(self._robot_config.get("firmware", "")),
                "serial": str(self._robot_config.get("serial", "")),
                "parameters": self._model.subclass, "baud": str(self._baud) if self._is_serial() else ""}

    @property
    def limits(self) -> DriveLimits:
        return self._limits

    @property
    def model(self) -> PioneerModel:
        return self._model

    @property
    def lost(self) -> bool:
        return self._lost

    def _check_failed(self) -> None:
        self._raise_if_failed()

    def _state_now(self) -> BaseState:
        return self._state

    def _drive(self, v: float, w: float) -> None:
        if not self._opened:
            raise DeviceError(f"{self.name}: drive() before open()")
        if self._lost:
            return  # reconnecting (maybe mid-handshake in the reader thread): do not wait for the lock
        with self._lock:
            self._last_drive = self.clock.now()
            if self._lost:
                return  # reconnecting: nothing to command; the loop sees the frozen timestamp
            if self._stale:
                v = w = 0.0  # no feedback: never drive blind
            try:
                self._send_motion(v, w)
            except PortError as exc:
                self._port_died(exc)
        self._raise_if_failed()

    def stop(self) -> None:
        """Zero motion, now; never raises (safe half-open or on a dead port)."""
        if self._lost:
            return  # the port is dead or being re-handshaken; the firmware stops on CLOSE / its watchdog
        with self._lock:
            self._cmd = (0.0, 0.0)
            if self._port is None or self._port.closed:
                return
            try:
                self._send_motion(0.0, 0.0)
            except (PortError, DeviceError) as exc:
                log.warning("%s: could not send stop (%s)", self.name, exc)

    def poll(self, now: float) -> None:
        """Lockstep service: drain the port, update state, send what is due."""
        if self._closed or not self._opened:
            return
        self._raise_if_failed()
        with self._lock:
            self._now = now
            if not self._lost and self._port is not None:
                try:
                    self._ingest(self._port.read_available(), now)
                except PortError as exc:
                    self._port_died(exc)
            self._housekeeping(now)
        self._raise_if_failed()

    # ---- lifecycle -------------------------------------------------------
    def _open(self) -> None:
        try:
            self._connect()
        except BaseException:
            if self._owns_port and self._port is not None:
                self._port.close()  # a failed open() must not keep the serial port locked
            self._port = None
            raise
        if self._pump is None:
            self._stop_evt.clear()
            self._thread = threading.Thread(target=self._reader, name=f"{self.name}-reader", daemon=True)
            self._thread.start()

    def _release(self) -> None:
        self._stop_evt.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        with self._lock:
            if self._port is not None and not self._port.closed:
                try:
                    self._write(encode(Cmd.CLOSE))
                except (PortError, DeviceError) as exc:
                    log.debug("%s: CLOSE not sent (%s)", self.name, exc)
            if self._owns_port and self._port is not None:
                self._port.close()
            self._port = None

    def _raise_if_failed(self) -> None:
        if self._error is not None:
            raise self._error

    # ---- connecting ------------------------------------------------------
    def _connect(self) -> None:
        if self._port is None or self._port.closed:
            if self._port_in is not None:
                self._port, self._owns_port = self._port_in, False
            else:
                self._port = open_port(self.config.port, baudrate=self._baud, timeout=READ_TIMEOUT)
                self._owns_port = True
        cfg = self.config
        link = PacketLink(self._port, self.clock, self._pump, self._stop_evt, self.name)
        self._link = link
        ident, baud = link.handshake(link.baud_plan(cfg.baud, cfg.baud_fallback), cfg.sync_tries, cfg.sync_timeout)
        self._identity = ident
        if baud is not None:
            self._baud = baud
        self._start_session()

    def _is_serial(self) -> bool:
        return "://" not in self.url

    def _start_session(self) -> None:
        cfg = self.config
        self._tracker = None
        self._robot_config = {}
        self._model = MODELS[cfg.model.lower()] if cfg.model else model_for(self._identity.get("subclass", ""))
        reported = self._identity.get("subclass", "")
        if cfg.model and reported and model_for(reported).subclass != self._model.subclass:
            # wrong conversion factors scale odometry, speeds and sonar ranges: say so loudly
            log.warning("%s: base.model forces the %s parameter set, but the robot says it is a %s; odometry, "
                        "speeds and sonar ranges will be scaled wrongly (set base.model to %s, or leave it out)",
                        self.name, self._model.subclass, reported, model_for(reported).subclass)
        now = self.clock.now()
        self._last_sip = self._last_bytes = self._now = now
        self._write(encode(Cmd.OPEN) + encode(Cmd.PULSE))
        if cfg.request_config:
            self._write(encode(Cmd.CONFIG, 1))
            deadline = self.clock.now() + cfg.config_timeout
            while (p := self._link.next_packet(deadline)) is not None:
                self._handle(p)
                if self._robot_config:
                    break
            if not self._robot_config:
                log.info("%s: no CONFIG reply within %.1f s; using %s defaults", self.name, cfg.config_timeout,
                         self._model.subclass)
        self._apply_limits()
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
        while self._link.queue:  # packets read before ENABLE went out
            self._handle(self._link.queue.popleft())
        for c in cmds:
            self._write(c)
        # a SIP sent after ENABLE, so state() (motors flag included) is meaningful when open() returns
        seen = self._tracker.sips if self._tracker is not None else 0
        deadline = self.clock.now() + cfg.lost_after
        while self._tracker is None or self._tracker.sips <= seen:
            p = self._link.next_packet(deadline)
            if p is None:
                raise DeviceTimeout(f"{self.name}: {self.url} answered the handshake but sent no SIP within "
                                    f"{cfg.lost_after:.1f} s of OPEN; is it a P2OS controller?")
            self._handle(p)
        self._stale = self._lost = False
        self._error = None
        self._cmd = (0.0, 0.0)

    def _apply_limits(self) -> None:
        cfg, m, rc = self.config, self._model, self._robot_config
        max_v = min(cfg.max_speed, m.max_v)
        max_w = min(cfg.max_turn_rate, m.max_w)
        if rc.get("trans_vel_top"):
            max_v = min(max_v, rc["trans_vel_top"] / 1000.0)
        if rc.get("rot_vel_top"):
            max_w = min(max_w, math.radians(rc["rot_vel_top"]))
        accel = cfg.accel or (rc.get("trans_accel") or 300) / 1000.0
        ang = cfg.angular_accel or math.radians(rc.get("rot_accel") or 100)
        self._limits = DriveLimits(max_v=max_v, max_w=max_w, max_accel=accel, max_angular_accel=ang,
                                   wheel_base=m.wheel_base)

    # ---- Speaker: tunes on the controller's buzzer -------------------------
    def say(self, phrase: str) -> None:
        """A Pioneer has no voice: play the tune that goes with the phrase (drivers.p2os.tunes)."""
        self.play(phrase)

    def play(self, sound: str) -> None:
        from drivers.p2os.codec import encode_say
        from drivers.p2os.tunes import tune_for

        self._check_not_closed()
        self._raise_if_failed()
        self._write(encode_say(tune_for(sound)))

    # ---- running ---------------------------------------------------------
    def _write(self, data: bytes) -> None:
        self._link.write(data)

    def _send_motion(self, v: float, w: float) -> None:
        m = self._model
        if self.config.drive_command == "vel2":
            half = w / m.diff_conv  # mm/s: R = v + w/DiffConv, L = v - w/DiffConv (sheet section 7)
            left = round((v * 1000.0 - half) / m.vel2_divisor)
            right = round((v * 1000.0 + half) / m.vel2_divisor)
            self._write(encode_vel2(max(-128, min(127, left)), max(-128, min(127, right))))
        else:
            self._write(encode(Cmd.VEL, round(v * 1000.0)) + encode(Cmd.RVEL, round(math.degrees(w))))
        self._cmd = (v, w)

    def _ingest(self, data: bytes, now: float) -> None:
        if data:
            self._last_bytes = now
            for p in self._link.parser.feed(data):
                self._handle(p)
        elif self._link.parser.pending and now - self._last_bytes > PARTIAL_TIMEOUT:
            n = self._link.parser.discard_partial()
            log.debug("%s: dropped %d bytes of a packet that never finished", self.name, n)

    def _handle(self, p: Packet) -> None:
        now = self.clock.now()
        if p.type in SIP_TYPES:
            try:
                sip = decode_sip(p)
            except ProtocolError as exc:
                log.warning("%s: %s; skipped", self.name, exc)
                return
            if self._tracker is None:
                self._tracker = StateTracker(self._model)
                self._apply_bumper_counts()
            extra = {"encoders": self._encoders} if self._encoders is not None else None
            self._state = self._tracker.update(sip, now, extra)
            if self._stale:
                log.info("%s: SIPs resumed after %.2f s", self.name, now - self._last_sip)
                self._stale = False
            self._last_sip = now
        elif p.type == PacketType.CONFIG:
            self._robot_config = decode_config(p)
            self._apply_bumper_counts()
            log.debug("%s: CONFIG %s", self.name, self._robot_config)
        elif p.type == PacketType.ENCODER:
            try:
                self._encoders = decode_encoder(p)
            except ProtocolError as exc:
                log.warning("%s: %s; skipped", self.name, exc)
        elif p.type in (0xFE, 0xFF):
            log.error("%s: the controller on %s reset itself", self.name, self.url)
            self._go_lost(DeviceError(f"{self.name}: the controller on {self.url} reset (packet {p.type:#x}); "
                                      "check its power supply"), now)
        else:
            log.debug("%s: ignored packet type %#x (%d bytes)", self.name, p.type, len(p.data))

    def _apply_bumper_counts(self) -> None:
        if self._tracker is not None and self._robot_config:
            fb, rb = self._robot_config.get("front_bumps"), self._robot_config.get("rear_bumps")
            if fb:
                self._tracker.front_bumpers = int(fb)
            if rb:
                self._tracker.rear_bumpers = int(rb)

    def _housekeeping(self, now: float) -> None:
        cfg = self.config
        if self._lost:
            if cfg.reconnect and now >= self._next_reconnect:
                self._try_reconnect()
            return
        try:
            if (cfg.command_timeout and self._cmd != (0.0, 0.0) and self._last_drive is not None
                    and now - self._last_drive > cfg.command_timeout):
                log.warning("%s: no drive() for %.2f s; stopping the base", self.name, now - self._last_drive)
                self._send_motion(0.0, 0.0)
            age = now - self._last_sip
            if age > cfg.lost_after:
                self._go_lost(DeviceTimeout(
                    f"{self.name}: no SIP from {self.url} for {age:.1f} s; the robot stopped reporting "
                    "(cable, power or a crashed controller?)"), now)
                return
            if age > cfg.stale_after and not self._stale:
                log.warning("%s: no SIP from %s for %.2f s; stopping the base until it reports again",
                            self.name, self.url, age)
                self._stale = True
                self._send_motion(0.0, 0.0)
            if now - self._link.last_tx >= cfg.pulse_interval:
                if self._cmd != (0.0, 0.0):
                    self._send_motion(*self._cmd)  # ARIA re-sends VEL/RVEL every 500 ms
                else:
                    self._write(encode(Cmd.PULSE))
        except PortError as exc:
            self._port_died(exc)

    def _go_lost(self, err: BaseException, now: float) -> None:
        log.error("%s", err)
        if self._port is not None and not self._port.closed:
            try:
                self._send_motion(0.0, 0.0)
            except (PortError, DeviceError):
                pass
        self._lost = True
        self._cmd = (0.0, 0.0)
        if self.config.reconnect:
            self._next_reconnect = now + self._backoff
            log.info("%s: reconnecting in %.1f s", self.name, self._backoff)
        else:
            self._error = err

    def _port_died(self, exc: PortError) -> None:
        if self._lost:
            return  # already handled (the reader thread and drive() can both see it)
        err = PortError(f"{self.name}: {exc}")
        err.__cause__ = exc
        if self._owns_port and self._port is not None:
            self._port.close()
        self._go_lost(err, self._now if self._pump is not None else self.clock.now())

    def _try_reconnect(self) -> None:
        log.info("%s: trying to reconnect to %s", self.name, self.url)
        try:
            if self._owns_port and self._port is not None:
                self._port.close()
                self._port = None
            self._connect()
        except DeviceClosed:
            raise
        except (PortError, DeviceTimeout, ProtocolError, DeviceError) as exc:
            self._backoff = min(self._backoff * 2.0, self.config.reconnect_backoff_max)
            self._next_reconnect = self.clock.now() + self._backoff
            log.warning("%s: reconnect failed (%s); next try in %.1f s", self.name, exc, self._backoff)
            return
        self._backoff = self.config.reconnect_backoff
        log.info("%s: reconnected", self.name)

    def _reader(self) -> None:
        """REAL mode: block on the port (bounded), feed the core, keep the session alive."""
        try:
            self._read_loop()
        except Exception as exc:  # never die silently: record it so the loop's next call reports it
            if self._stop_evt.is_set():
                return  # close() pulled the port from under a reconnect: nothing to report
            log.exception("%s: reader thread failed", self.name)
            self._error = DeviceError(f"{self.name}: reader thread failed on {self.url}: {exc!r}")
            self._error.__cause__ = exc

    def _read_loop(self) -> None:
        while not self._stop_evt.is_set():
            data = b""
            port = self._port
            if not self._lost and port is not None and not port.closed:
                try:
                    data = port.read(4096)
                except PortError as exc:
                    with self._lock:
                        if not self._lost:
                            self._port_died(exc)
                except (TypeError, AttributeError, ValueError):
                    if not port.closed:
                        raise
                    continue  # closed under us (drive() saw the port die first)
            elif self._stop_evt.wait(min(READ_TIMEOUT, max(0.0, self._next_reconnect - self.clock.now()))):
                break
            now = self.clock.now()
            with self._lock:
                if self._stop_evt.is_set():
                    break
                self._now = now
                self._ingest(data, now)
                self._housekeeping(now)
            if self._error is not None:
                break


P2osBase = P2OS  # the name robot/assemble.py's driver table uses
