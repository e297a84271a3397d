"""The Kobuki driver: feedback stream in, base-control commands out, one protocol core, two runners.

REAL mode (no pump): a reader thread blocks on the port (with its timeout),
feeds the parser and sends due refreshes. LOCKSTEP mode (pump given): no
threads; open() calls pump() wherever it would wait, and the simulation
runner calls poll(now) once per step (docs/design.md, "Time and I/O").

Safety (sheet §3, §8): the base is not known to stop by itself when
commands stop, so the driver stops it on its own command timeout, on link
loss (no valid packet for `feedback_timeout`), on a dead port where it still
can, and on close. Bumper/cliff reactions are the host's job (firmware
>= 1.1.2 has no safety controller): the state carries them and logs edges.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass
from typing import Callable

from drivers.clock import Clock
from drivers.errors import DeviceTimeout, PortError, ProtocolError
from drivers.interfaces import DriveBase, Speaker
from drivers.kobuki import codec, models
from drivers.kobuki.config import KobukiConfig
from drivers.kobuki.feedback import (BUMPER_CENTRE, BUMPER_LEFT, BUMPER_RIGHT, CLIFF_CENTRE, CLIFF_LEFT,
                                     CLIFF_RIGHT, OVER_CURRENT_LEFT, OVER_CURRENT_RIGHT, WHEEL_DROP_LEFT,
                                     WHEEL_DROP_RIGHT, Feedback, decode_feedback, unique_id_text)
from drivers.kobuki.odometry import Odometry
from drivers.transport import Port, open_port
from drivers.types import BaseState, DeviceInfo, DriveLimits

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class KobukiEvent:
    """An edge of a bumper, cliff sensor, wheel drop or button, stamped on the shared clock."""

    timestamp: float
    kind: str  # "bumper", "cliff", "wheel_drop", "button"
    which: str  # "left", "centre", "right" (buttons: "B0".."B2")
    active: bool


_EDGES = (("bumper", "bumper", ((BUMPER_LEFT, "left"), (BUMPER_CENTRE, "centre"), (BUMPER_RIGHT, "right"))),
          ("cliff", "cliff", ((CLIFF_LEFT, "left"), (CLIFF_CENTRE, "centre"), (CLIFF_RIGHT, "right"))),
          ("wheel_drop", "wheel_drop", ((WHEEL_DROP_LEFT, "left"), (WHEEL_DROP_RIGHT, "right"))),
          ("button", "buttons", ((0x01, "B0"), (0x02, "B1"), (0x04, "B2"))))


class KobukiBase(DriveBase, Speaker):
    """A Kobuki base (also its speaker: tones and the firmware's sound sequences)."""

    name = "kobuki"

    def __init__(self, config: KobukiConfig, clock: Clock, port: Port | None = None,
                 pump: Callable[[], None] | None = None, name: str | None = None) -> None:
        super().__init__(name)
        self.config = config
        self.clock = clock
        self._port = port
        self._own_port = port is None
        self._pump = pump
        self._parser = codec.PacketParser()
        self._odom = Odometry(models.WHEEL_BASE, models.METRES_PER_TICK, use_gyro=config.heading == "gyro")
        self._lock = threading.RLock()
        self._wlock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._stop_evt = threading.Event()
        self._thread: threading.Thread | None = None
        self._state = BaseState(timestamp=0.0, pose_source="odometry")
        self._error: PortError | None = None
        self._reconnecting = False
        self._cmd = (0, 0)  # speed mm/s, radius mm as last sent
        self._nonzero = False
        self._last_drive = 0.0
        self._last_write = -math.inf
        self._last_packet: float | None = None
        self._alive = False
        self._bytes_seen = 0
        self._identity_until = math.inf
        self._reask = False  # ask for the identity again (after a link loss or reconnect)
        self._hw = self._fw = None
        self._udid: tuple[int, int, int] | None = None
        self._gains = None
        self._last_bits: dict[str, int] = {}
        self._events: list[KobukiEvent] = []
        self.packets = 0

    # ---- lifecycle ----------------------------------------------------------
    def _open(self) -> None:
        cfg = self.config
        self._stop_evt.clear()  # open() may be retried after a failed attempt
        if self._own_port:
            self._port = open_port(cfg.port, baudrate=cfg.baud, timeout=cfg.read_timeout)
        try:
            if self._pump is None:
                self._thread = threading.Thread(target=self._reader, name=f"{self.name}-reader", daemon=True)
                self._thread.start()
            if not self._wait(lambda: self.packets > 0, cfg.open_timeout):
                self._raise_error()
                if self._bytes_seen:
                    raise DeviceTimeout(
                        f"{self.name} on {self._port.url}: received {self._bytes_seen} bytes in {cfg.open_timeout} s "
                        f"but no valid Kobuki packet: wrong baud rate (a Kobuki runs at 115200 8N1, config has "
                        f"{cfg.baud}) or not a Kobuki on this port?")
                raise DeviceTimeout(
                    f"{self.name} on {self._port.url}: no feedback within {cfg.open_timeout} s (a Kobuki streams "
                    f"50 packets/s from power-on): is it switched on, is the USB cable in, is this the right port?")
            with self._lock:
                self._identity_until = self.clock.now() + cfg.identity_timeout
            self._request_identity()
            if not self._wait(lambda: self._udid is not None, cfg.identity_timeout):
                log.warning("%s: no version/unique-id reply within %.1f s; going on without them",
                            self.name, cfg.identity_timeout)
            self._raise_error()
            self._check_firmware()
            self._send(0, 0)
        except BaseException:
            self._release()
            raise
        log.info("%s: open on %s (%s)", self.name, self._port.url, self.info.firmware or "firmware unknown")

    def _release(self) -> None:
        self._stop_evt.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout=2.0)
        port = self._port
        if port is not None:
            port.close()

    def _check_firmware(self) -> None:
        fw = self._fw
        if fw is None:
            return
        if fw.major != models.FIRMWARE_MAJOR:
            raise ProtocolError(f"{self.name} on {self._port.url}: firmware {fw} is not a 1.x Kobuki firmware; "
                                f"this driver (like kobuki_core) speaks only major version 1")
        if str(fw) not in models.RECOMMENDED_FIRMWARE:
            log.warning("%s: firmware %s; recommended %s", self.name, fw, " or ".join(models.RECOMMENDED_FIRMWARE))

    def _wait(self, cond: Callable[[], bool], timeout: float) -> bool:
        """Wait until cond() or `timeout` on the injected clock (lockstep) / real seconds (reader thread)."""
        if self._pump is None:
            with self._cond:
                return self._cond.wait_for(
                    lambda: cond() or (self._error is not None and not self._reconnecting), timeout) and cond()
        t0 = self.clock.now()
        while not cond():
            if self._error is not None or self.clock.now() - t0 > timeout:
                return False
            self._pump()
            try:
                self._ingest(self._port.read_available(), self.clock.now())
            except PortError as exc:
                self._fail(exc)
        return True

    # ---- I/O runners ----------------------------------------------------------
    def poll(self, now: float) -> None:
        """LOCKSTEP: drain the port, update state, send what is due. Re-raises a dead port."""
        self._check_not_closed()
        self._raise_error()
        try:
            self._ingest(self._port.read_available(), now)
            self._service(now)
        except PortError as exc:
            self._fail(exc)
            raise

    def _reader(self) -> None:
        while not self._stop_evt.is_set():
            try:
                data = self._port.read(4096)
                now = self.clock.now()
                self._ingest(data, now)
                self._service(now)
            except PortError as exc:
                if self._stop_evt.is_set():
                    return
                retry = self.config.reconnect and self._own_port and self._opened
                self._reconnecting = retry
                self._fail(exc)
                if not (retry and self._reconnect()):
                    self._reconnecting = False
                    return

    def _reconnect(self) -> bool:
        """Reopen config.port with doubling back-off until it works or the driver is closed."""
        wait = 0.2
        old = self._port
        if old is not None:
            old.close()
        while not self._stop_evt.wait(wait):
            try:
                port = open_port(self.config.port, baudrate=self.config.baud, timeout=self.config.read_timeout)
            except PortError as exc:
                log.info("%s: reconnect failed (%s); next try in %.1f s", self.name, exc, wait)
                wait = min(wait * 2.0, self.config.reconnect_max_interval)
                continue
            with self._cond:
                self._port = port
                self._error = None
                self._reconnecting = False
                self._parser.reset()
                self._odom.rebase()
                self._alive = False
                self._cmd, self._nonzero = (0, 0), False
                self._identity_until = self.clock.now() + self.config.identity_timeout
                self._reask = True
            log.warning("%s: reconnected to %s", self.name, self.config.port)
            return True
        return False

    def _fail(self, exc: PortError) -> None:
        with self._cond:
            if self._error is None:
                log.error("%s: port died: %s", self.name, exc)
            self._error = exc
            self._alive = False
            self._cond.notify_all()
        try:  # the port may still write even if reads fail: stop the motors if we can
            self._write(codec.encode_base_control(0, 0))
        except PortError:
            pass

    def _raise_error(self) -> None:
        err = self._error
        if err is not None and not self._reconnecting:
            raise err

    # ---- protocol core ----------------------------------------------------------
    def _ingest(self, data: bytes, now: float) -> None:
        if not data:
            return
        with self._cond:
            self._bytes_seen += len(data)
            before = self._parser.dropped_bytes
            payloads = self._parser.feed(data)
            dropped = self._parser.dropped_bytes - before
            if dropped:
                log.info("%s: skipped %d bytes of garbage or bad packets (resync)", self.name, dropped)
            for payload in payloads:
                self._handle(decode_feedback(payload), now)
            if payloads:
                self._cond.notify_all()

    def _handle(self, fb: Feedback, now: float) -> None:
        if fb.hardware_version is not None:
            self._hw = fb.hardware_version
        if fb.firmware_version is not None:
            self._fw = fb.firmware_version
        if fb.unique_id is not None:
            self._udid = fb.unique_id
            self._reask = False
        if fb.controller is not None:
            self._gains = fb.controller
        if fb.core is None:
            return
        self.packets += 1
        if not self._alive:
            if self._last_packet is not None:
                log.warning("%s: feedback resumed after %.2f s", self.name, now - self._last_packet)
            if self._reask:
                self._identity_until = now + self.config.identity_timeout
            self._alive = True
        self._last_packet = now
        core = fb.core
        self._odom.update(core, fb.inertia)
        self._edges(core, now)
        oc = core.over_current
        bits = core.bumper, core.cliff, core.wheel_drop
        extra = {"firmware_time_ms": core.timestamp_ms, "buttons": core.buttons, "charger": core.charger_state,
                 "over_current": (bool(oc & OVER_CURRENT_LEFT), bool(oc & OVER_CURRENT_RIGHT)),
                 "pwm": (core.left_pwm, core.right_pwm), "distance": self._odom.distance}
        if fb.inertia is not None:
            extra["gyro_angle"] = math.radians(fb.inertia.angle_cdeg / 100.0)
            extra["gyro_rate"] = math.radians(fb.inertia.rate_cdeg_s / 100.0)
        if fb.cliff_adc is not None:
            extra["cliff_adc"] = fb.cliff_adc
        if fb.dock_ir is not None:
            extra["dock_ir"] = fb.dock_ir
        if fb.current is not None:
            extra["motor_current"] = fb.current
        if fb.digital_in is not None:
            extra["digital_in"], extra["analog_in"] = fb.digital_in, fb.analog_in
        volts = core.battery_voltage
        self._state = BaseState(
            timestamp=now, pose=self._odom.pose, v=self._odom.v, w=self._odom.w,
            bumpers=(bool(bits[0] & BUMPER_LEFT), bool(bits[0] & BUMPER_CENTRE), bool(bits[0] & BUMPER_RIGHT)),
            cliffs=(bool(bits[1] & CLIFF_LEFT), bool(bits[1] & CLIFF_CENTRE), bool(bits[1] & CLIFF_RIGHT)),
            wheel_drops=(bool(bits[2] & WHEEL_DROP_LEFT), bool(bits[2] & WHEEL_DROP_RIGHT)),
            battery_voltage=volts,
            battery_fraction=models.battery_fraction(volts, charged=core.charger_state.endswith("_charged")),
            motors_enabled=oc == 0, stalled=(bool(oc & OVER_CURRENT_LEFT), bool(oc & OVER_CURRENT_RIGHT)),
            pose_source="odometry", extra=extra)
        if (self._udid is None or self._reask) and now <= self._identity_until:
            self._request_identity()

    def _edges(self, core, now: float) -> None:
        for kind, attr, table in _EDGES:
            new = getattr(core, attr)
            old = self._last_bits.get(kind, 0)
            if new == old:
                continue
            self._last_bits[kind] = new
            for bit, which in table:
                if (new ^ old) & bit:
                    ev = KobukiEvent(now, kind, which, bool(new & bit))
                    self._events.append(ev)
                    del self._events[:-100]
                    log.info("%s: %s %s %s", self.name, kind, which, "on" if ev.active else "off")

    def _service(self, now: float) -> None:
        """Link-loss and command timeouts, and the base-control refresh."""
        cfg = self.config
        with self._lock:
            if self.packets == 0:  # like kobuki_core: say nothing until the base has spoken
                return
            if self._alive and self._last_packet is not None and now - self._last_packet > cfg.feedback_timeout:
                self._alive = False
                log.warning("%s: no valid feedback for %.2f s (stream frozen or cable loose); commanding stop",
                            self.name, now - self._last_packet)
                self._send(0, 0, now)
                self._reask = True  # re-ask versions when it comes back: it may be another base
                return
            if self._nonzero and now - self._last_drive > cfg.command_timeout:
                log.info("%s: no drive() for %.2f s; commanding stop", self.name, now - self._last_drive)
                self._send(0, 0, now)
                return
            if now - self._last_write >= cfg.refresh_interval:
                self._send(*self._cmd, now=now)

    def _send(self, speed: int, radius: int, now: float | None = None) -> None:
        with self._lock:
            self._cmd = (speed, radius)
            self._nonzero = speed != 0
            self._last_write = self.clock.now() if now is None else now
        self._write(codec.encode_base_control(speed, radius))

    def _write(self, data: bytes) -> None:
        port = self._port
        if port is None or port.closed:
            return
        with self._wlock:
            port.write(data)

    def _request_identity(self) -> None:
        self._write(codec.encode_request_extra(codec.EXTRA_IDENTITY))
        if self._gains is None:
            self._write(codec.encode_get_controller_gain())

    # ---- DriveBase -------------------------------------------------------------
    def _check_failed(self) -> None:
        self._raise_error()

    def _drive(self, v: float, w: float) -> None:
        cfg = self.config  # DriveBase.drive() checked closed, the reader, finiteness and the limits
        outer = abs(v) + abs(w) * models.WHEEL_BASE / 2.0
        if outer > cfg.max_speed:  # keep the arc, slow down so no wheel exceeds the limit
            v, w = v * cfg.max_speed / outer, w * cfg.max_speed / outer
        speed, radius = codec.base_control_from_velocity(v, w, models.WHEEL_BASE)
        if self._opened and not self._alive:  # never move blind: no feedback, no motion
            speed, radius = 0, 0
        now = self.clock.now()
        with self._lock:
            self._last_drive = now
        if self._error is not None:  # reconnecting: nothing to write to
            return
        try:
            self._send(speed, radius, now)
        except PortError as exc:
            self._fail(exc)
            raise

    def stop(self) -> None:
        try:
            if self._port is not None and self._error is None:
                self._send(0, 0)
        except PortError as exc:
            self._fail(exc)

    def _state_now(self) -> BaseState:
        self._raise_error()
        return self._state

    def wait_until(self, predicate: Callable[[BaseState], bool], timeout: float) -> bool:
        """Block until predicate(newest state) holds or `timeout` s pass (lockstep: pumps the simulation).

        For bench commands and tests; the control loop never blocks on it.
        """
        self._check_not_closed()
        ok = self._wait(lambda: predicate(self._state), timeout)
        self._raise_error()
        return ok

    def events(self) -> list[KobukiEvent]:
        """Bumper/cliff/wheel-drop/button edges since the last call (newest last, at most 100 kept)."""
        with self._lock:
            out, self._events = self._events, []
        return out

    @property
    def alive(self) -> bool:
        """True while valid feedback keeps arriving within `feedback_timeout`."""
        return self._alive

    @property
    def limits(self) -> DriveLimits:
        return DriveLimits(max_v=self.config.max_speed, max_w=self.config.max_turn_rate,
                           max_accel=models.ACCEL, max_angular_accel=models.ANGULAR_ACCEL,
                           wheel_base=models.WHEEL_BASE)

    @property
    def info(self) -> DeviceInfo:
        details = {"hardware_version": str(self._hw) if self._hw else None,
                   "firmware_version": str(self._fw) if self._fw else None,
                   "unique_id": unique_id_text(self._udid) if self._udid else None}
        if self._gains is not None:
            g = self._gains
            details["wheel_pid"] = {"type": "user" if g.gain_type else "factory",
                                    "p": g.p / 1000.0, "i": g.i / 1000.0, "d": g.d / 1000.0}
        return DeviceInfo(kind="kobuki", model=f"Kobuki (hardware {self._hw})" if self._hw else "Kobuki",
                          firmware=str(self._fw) if self._fw else "", serial=details["unique_id"] or "",
                          port=self._port.url if self._port else self.config.port, details=details)

    # ---- Speaker -------------------------------------------------------------
    def say(self, phrase: str) -> None:
        """No speech on a Kobuki: a phrase naming a sound sequence plays it, anything else the 'button' chirp."""
        key = phrase.strip().lower().replace(" ", "_").replace("-", "_")
        self.play(key if key in codec.SOUND_SEQUENCES else "button")

    def play(self, sound: str) -> None:
        """Play a firmware sound sequence by name: on, off, recharge, button, error, cleaning_start, cleaning_end."""
        self._check_not_closed()
        self._raise_error()
        seq = codec.SOUND_SEQUENCES.get(sound)
        if seq is None:
            log.warning("%s: no sound %r (have %s); playing 'button'", self.name, sound,
                        ", ".join(codec.SOUND_SEQUENCES))
            seq = codec.SOUND_SEQUENCES["button"]
        self._write(codec.encode_sound_sequence(seq))

    def beep(self, frequency: float, duration: float) -> None:
        """One tone: `frequency` in Hz, `duration` in s (the firmware takes 1..255 ms)."""
        self._check_not_closed()
        self._raise_error()
        self._write(codec.encode_sound(frequency, duration))


Kobuki = KobukiBase  # short alias
