"""Sony VISCA pan-tilt-zoom camera driver (EVI-D30 / D70 / D100, or any VISCA head).

Radians in, native units on the wire. REP-103 angles (core.types): +pan
turns left, +tilt looks up; VISCA's +pan is to the right (sheet 6), so pan
flips sign here and nowhere else.

The protocol rules live in `drivers.visca.session` (sans-I/O); this module
opens the port, runs the handshake, converts units, polls the position and
runs either a reader thread (REAL mode) or nothing at all (LOCKSTEP mode,
`pump` given; the simulation runner calls `poll(now)` each step).
"""

from __future__ import annotations

import logging
import math
import threading
from collections import deque
from typing import Callable

from core.clock import Clock
from core.errors import DeviceError, DeviceFailed, DeviceTimeout, PortError
from drivers.interfaces import PanTilt
from drivers.transport import open_port
from core.types import DeviceInfo, PanTiltLimits, PanTiltState
from drivers.udp_port import open_udp
from drivers.visca import codec
from drivers.visca.config import ViscaConfig
from drivers.visca.models import MODELS, ViscaModel, model_by_id, speed_byte
from drivers.visca.session import Request, ViscaSession

log = logging.getLogger(__name__)

READ_TIMEOUT = 0.02  # s: the reader thread wakes this often to send due inquiries


class ViscaPanTilt(PanTilt):
    """A VISCA head behind `config.port`: serial path, socket://host:port (raw VISCA) or udp://host:52381."""

    def __init__(self, config: ViscaConfig, clock: Clock, port=None, pump: Callable[[], None] | None = None,
                 name: str | None = None) -> None:
        super().__init__(name or f"visca camera {config.address} on {config.port}")
        self.config = config
        self.model: ViscaModel = MODELS[config.model]
        self.clock = clock
        self._port = port
        self._owns_port = port is None
        self._pump = pump
        self.ip = config.port.startswith("udp://")
        self._lock = threading.RLock()
        self._session: ViscaSession | None = None
        self._state = PanTiltState(timestamp=-math.inf)
        self._history: deque[PanTiltState] = deque(maxlen=64)  # recent answers, for position_at()
        self._units = (0, 0)
        self._zoom_units = 0
        self._info = DeviceInfo(kind="pantilt", model=config.model, port=config.port)
        self._dead: PortError | None = None
        self._failure: tuple[BaseException, str] | None = None  # any other exception of the I/O, and where
        self._thread: threading.Thread | None = None
        self._stop_evt = threading.Event()
        self._next_pt_inq = 0.0
        self._next_zoom_inq = 0.0
        self._last_drive: tuple | None = None
        self._last_move: tuple | None = None
        self._zooming = False
        self._stale_logged = False
        self.answered = threading.Condition(self._lock)  # notified on every position answer (tests, capture)

    # ---- lifecycle -------------------------------------------------------------------
    def _open(self) -> None:
        cfg = self.config
        if self._port is None:
            if self.ip:
                self._port = open_udp(cfg.port, timeout=READ_TIMEOUT)
            else:
                self._port = open_port(cfg.port, baudrate=cfg.baud, timeout=READ_TIMEOUT)
        self._session = ViscaSession(1 if self.ip else cfg.address, self.ip, cfg.ack_timeout, cfg.retries,
                                     cfg.completion_timeout, self.name)
        try:
            self._handshake()
        except BaseException:
            self._release()
            raise
        if self._pump is None:
            self._thread = threading.Thread(target=self._reader, name=f"visca-{cfg.port}", daemon=True)
            self._thread.start()

    def _handshake(self) -> None:
        s, addr = self._session, self._session.address
        if self.ip:
            self._wait(Request("RESET", codec.CONTROL_RESET, "control"))
            self._wait(Request("IF_Clear", codec.if_clear(addr), "setting"))
        else:
            r = self._wait(Request("AddressSet", codec.address_set(), "broadcast"))
            cameras = r.reply.data[0] - 1 if r.reply and r.reply.kind == "address_set" else 0
            if cameras < addr:
                raise DeviceError(f"{self.name}: {cameras} camera(s) answered AddressSet, so there is no camera "
                                  f"at address {addr}; check `address` and the daisy chain")
            self._wait(Request("IF_Clear", codec.if_clear(None), "broadcast"))
        try:
            v = self._wait(Request("Version inquiry", codec.version_inquiry(addr), "inquiry"))
            vendor, model_id, rom, sockets = codec.parse_version(v.reply.data)
            seen = model_by_id(model_id)
            if seen is not None and seen is not self.model:
                log.warning("%s: camera says it is an %s but the config says %s; ranges and speeds follow the "
                            "config", self.name, seen.name, self.model.name)
            # twins share a model id (the D31 answers as the D30): name the head as configured then
            said = self.config.model if seen is self.model else seen.name if seen else f"VISCA model {model_id:#06x}"
            self._info = DeviceInfo(kind="pantilt", model=said,
                                    firmware=f"ROM {rom:04X}", port=self.config.port,
                                    details={"vendor": vendor, "model_id": model_id, "sockets": sockets,
                                             "configured_model": self.config.model})
        except (DeviceError, ValueError) as exc:  # some VISCA heads do not answer it: not fatal
            s.take_errors()
            log.warning("%s: no usable version answer (%s); assuming %s", self.name, exc, self.model.name)
        self._wait(self._pt_inquiry())
        self._wait(self._zoom_inquiry())
        log.info("%s: ready (%s, %s)", self.name, self._info.model, self._info.firmware or "version unknown")

    def _wait(self, req: Request) -> Request:
        """Send `req` and wait (on the injected clock) until it is answered; raise its error if it failed."""
        s = self._session
        deadline = self.clock.now() + self.config.open_timeout
        spins = int(self.config.open_timeout / min(READ_TIMEOUT, 0.001) + 1000)
        with self._lock:
            s.submit(req)
            self._write(s.service(self.clock.now()))
        while not req.done:
            if self._pump is not None:
                self._pump()
                data = self._port.read_available()
            else:
                data = self._port.read(4096)
            with self._lock:
                now = self.clock.now()
                s.feed(data, now)
                self._write(s.service(now))
            spins -= 1
            if not req.done and (self.clock.now() > deadline or spins <= 0):
                raise DeviceTimeout(f"{self.name}: no answer to {req.name} within {self.config.open_timeout:.1f} s; "
                                    f"{self._hint()}")
        if req.error is not None:
            s.errors = [e for e in s.errors if e is not req.error]
            raise req.error
        return req

    def _hint(self) -> str:
        if self.ip:
            return ("check the camera's IP address, that VISCA over IP is enabled on that port (Sony: 52381) and "
                    "that no firewall drops UDP")
        if self.config.port.startswith("socket://"):
            return "check the host and port (PTZOptics-style raw VISCA is TCP 5678) and the camera's power"
        return ("check the camera is on (not standby), the RS-232 cable is the VISCA cross type into VISCA IN, "
                f"the baud ({self.config.baud}) matches the camera and DTR is held high")

    def _release(self) -> None:
        self._stop_evt.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        if self._owns_port and self._port is not None:
            self._port.close()

    # ---- I/O core --------------------------------------------------------------------
    def _write(self, packets: list[bytes]) -> None:
        for p in packets:
            self._port.write(p)

    def _step(self, data: bytes, now: float) -> None:
        """Feed what came, ask for the position when due, send what the session allows. Holds the lock."""
        s = self._session
        s.feed(data, now)
        if s.network_changed and not self.ip:
            s.network_changed = False
            s.submit(Request("AddressSet", codec.address_set(), "broadcast"))
            s.submit(Request("IF_Clear", codec.if_clear(None), "broadcast"))
        if now >= self._next_pt_inq and not s.pending("PanTilt position inquiry"):
            self._next_pt_inq = now + self.config.poll_interval
            s.submit(self._pt_inquiry())
        if now >= self._next_zoom_inq and not s.pending("Zoom position inquiry"):
            self._next_zoom_inq = now + self.config.zoom_poll_interval
            s.submit(self._zoom_inquiry())
        age = now - self._state.timestamp
        if age > 5 * self.config.poll_interval + self.config.ack_timeout and not self._stale_logged:
            self._stale_logged = True
            log.warning("%s: no position answer for %.1f s; position() is stale", self.name, age)
        self._write(s.service(now))

    def _reader(self) -> None:
        while not self._stop_evt.is_set():
            try:
                data = self._port.read(4096)
                with self._lock:
                    self._step(data, self.clock.now())
            except PortError as exc:
                if not self._stop_evt.is_set():
                    log.error("%s: port died: %s", self.name, exc)
                    self._dead = exc
                return
            except Exception as exc:  # noqa: BLE001 - never die silently: recorded, re-raised by the next call
                if not self._stop_evt.is_set():
                    self._fail(exc, "reader thread")
                return

    def poll(self, now: float) -> None:
        """Lockstep: drain the port, update state, send due inquiries and queued commands."""
        self._check()
        try:
            with self._lock:
                self._step(self._port.read_available(), now)
        except PortError as exc:
            self._dead = exc
            raise
        except Exception as exc:  # noqa: BLE001 - recorded, so every later call reports it too
            self._fail(exc, "poll")
            self._raise_failure()

    def _fail(self, exc: BaseException, where: str) -> None:
        """Record a failure of the I/O that is not a dead port, and stop the head while the port still writes."""
        if self._failure is not None:
            return
        self._failure = (exc, where)
        log.error("%s: %s failed on %s: %r; stopping the head", self.name, where, self.config.port, exc)
        try:
            self._write_stop()
        except Exception as err:  # noqa: BLE001 - the port may be part of what failed
            log.warning("%s: could not send stop after the failure: %s", self.name, err)

    def _raise_failure(self) -> None:
        if self._failure is not None:
            exc, where = self._failure
            raise DeviceFailed.of(self.name, exc, f"{where} on {self.config.port}")

    def _check(self) -> None:
        self._check_not_closed()
        if self._dead is not None:
            raise self._dead
        self._raise_failure()
        if self._session is None:
            raise DeviceError(f"{self.name}: not open; call open() first")
        errs = self._session.take_errors()
        if errs:
            raise errs[0]

    def _send(self, name: str, packet: bytes, group: str, kind: str = "command", on_done=None) -> Request:
        self._check()
        req = Request(name, packet, kind, group=group, on_done=on_done)
        try:
            with self._lock:
                self._session.submit(req)
                self._write(self._session.service(self.clock.now()))
        except PortError as exc:
            self._dead = exc
            raise
        return req

    # ---- answers -----------------------------------------------------------------------
    def _pt_inquiry(self) -> Request:
        return Request("PanTilt position inquiry", codec.pan_tilt_position_inquiry(self._session.address),
                       "inquiry", on_done=self._on_pt_answer)

    def _zoom_inquiry(self) -> Request:
        return Request("Zoom position inquiry", codec.zoom_position_inquiry(self._session.address), "inquiry",
                       on_done=self._on_zoom_answer)

    def _on_pt_answer(self, req: Request) -> None:
        if req.reply is None or req.reply.kind != "answer":
            return
        try:
            pan_u, tilt_u = codec.parse_pan_tilt(req.reply.data)
        except ValueError as exc:
            log.warning("%s: %s", self.name, exc)
            return
        moved = abs(pan_u - self._units[0]) > 1 or abs(tilt_u - self._units[1]) > 1
        self._units = (pan_u, tilt_u)
        self._publish(moved)

    def _on_zoom_answer(self, req: Request) -> None:
        if req.reply is not None and req.reply.kind == "answer":
            try:
                self._zoom_units = codec.parse_zoom(req.reply.data)
            except ValueError as exc:
                log.warning("%s: %s", self.name, exc)

    def _publish(self, moved: bool) -> None:
        s = self._session
        commanded = s.busy("pt") and self._last_drive != ("stop",)
        pan = -math.radians(self.model.pan_deg(self._units[0]))
        tilt = math.radians(self.model.tilt_deg(self._units[1]))
        zoom = min(1.0, self._zoom_units / self.model.zoom_max)
        self._state = PanTiltState(self.clock.now(), pan, tilt, moving=moved or commanded, zoom=zoom)
        self._history.append(self._state)
        self._stale_logged = False
        self.answered.notify_all()

    # ---- PanTilt -----------------------------------------------------------------------
    def _position_now(self) -> PanTiltState:
        if self._dead is not None:
            raise self._dead
        self._raise_failure()
        return self._state

    def position_at(self, t: float) -> PanTiltState:
        """The head at time `t` (s, shared clock), interpolated between the two answers around it.

        For stamping a frame with the pan/tilt at its capture time: answers
        come every `poll_interval`, so the newest one can be that old.
        Before the oldest kept answer, the oldest; after the newest, the newest.
        """
        if self._dead is not None:
            raise self._dead
        self._raise_failure()
        with self._lock:
            hist = list(self._history)
        if not hist or t >= hist[-1].timestamp:
            return self._state
        if t <= hist[0].timestamp:
            return hist[0]
        for a, b in zip(hist, hist[1:]):
            if a.timestamp <= t <= b.timestamp:
                f = (t - a.timestamp) / (b.timestamp - a.timestamp) if b.timestamp > a.timestamp else 1.0
                return PanTiltState(t, a.pan + f * (b.pan - a.pan), a.tilt + f * (b.tilt - a.tilt),
                                    moving=a.moving or b.moving, zoom=a.zoom + f * (b.zoom - a.zoom))
        return self._state

    @property
    def limits(self) -> PanTiltLimits:
        return self.model.limits()

    @property
    def info(self) -> DeviceInfo:
        return self._info

    def _clamp(self, pan: float, tilt: float) -> tuple[int, int]:
        """Radians to native units inside the model's range; out-of-range asks are clipped and logged."""
        m = self.model
        if not (math.isfinite(pan) and math.isfinite(tilt)):
            raise ValueError(f"{self.name}: pan/tilt must be finite numbers, got {pan}, {tilt}")
        pu = round(-math.degrees(pan) * m.pan_units_per_deg)
        tu = round(math.degrees(tilt) * m.tilt_units_per_deg)
        cp, ct = min(m.pan_max, max(m.pan_min, pu)), min(m.tilt_max, max(m.tilt_min, tu))
        if (cp, ct) != (pu, tu):
            lim = self.limits
            log.warning("%s: pan %.3f / tilt %.3f rad is outside the %s range (pan %.3f..%.3f, tilt %.3f..%.3f); "
                        "clipped", self.name, pan, tilt, m.name, lim.pan_min, lim.pan_max, lim.tilt_min, lim.tilt_max)
        return cp, ct

    def _speeds(self, speed: float | None) -> tuple[int, int]:
        f = min(self.config.max_speed, 1.0 if speed is None else max(0.0, min(1.0, speed)))
        m = self.model
        return (speed_byte(m.pan_speeds_deg, f * m.pan_speeds_deg[-1]),
                speed_byte(m.tilt_speeds_deg, f * m.tilt_speeds_deg[-1]))

    def _check_failed(self) -> None:
        self._check()

    def _warn_clipped(self, pan: float, tilt: float) -> None:
        lim = self.limits
        log.warning("%s: pan %.3f / tilt %.3f rad is outside the %s range (pan %.3f..%.3f, tilt %.3f..%.3f); "
                    "clipped", self.name, pan, tilt, self.model.name, lim.pan_min, lim.pan_max, lim.tilt_min,
                    lim.tilt_max)

    def _move_to(self, pan: float, tilt: float, speed: float | None) -> None:
        """Absolute move (rad); `speed` a fraction 0..1 of the top speed. Completion frees the socket."""
        pu, tu = self._clamp(pan, tilt)
        vv, ww = self._speeds(speed)
        self._last_drive = None
        key = ("abs", pu, tu, vv, ww)
        if key == self._last_move and self._session is not None and self._session.busy("pt"):
            self._check()
            return  # a loop re-asking for the same target each tick: that move is already on its way
        self._last_move = key
        self._send("AbsolutePosition", codec.absolute_position(self._session.address, vv, ww, pu, tu), "pt")

    def move_by(self, dpan: float, dtilt: float, speed: float | None = None) -> None:
        """Relative move (rad) from where the camera is; the end point is kept inside the range."""
        st = self.position()
        pu, tu = self._clamp(st.pan + dpan, st.tilt + dtilt)
        vv, ww = self._speeds(speed)
        self._last_drive = self._last_move = None
        self._send("RelativePosition", codec.relative_position(
            self._session.address, vv, ww, pu - self._units[0], tu - self._units[1]), "pt")

    def _move_rate(self, pan_rate: float, tilt_rate: float) -> None:
        """Drive at rad/s (REP-103 signs) until told otherwise; the nearest speed step of the model is used."""
        m = self.model
        cap_p, cap_t = m.pan_speeds_deg[-1] * self.config.max_speed, m.tilt_speeds_deg[-1] * self.config.max_speed
        dp, dt = -math.degrees(pan_rate), math.degrees(tilt_rate)
        pd = 0 if abs(dp) < m.pan_speeds_deg[0] / 2 else (1 if dp > 0 else -1)
        td = 0 if abs(dt) < m.tilt_speeds_deg[0] / 2 else (1 if dt > 0 else -1)
        if pd == 0 and td == 0:
            if self._last_drive == ("stop",):
                self._check()
                return  # already stopped: a loop sending (0, 0) every tick must not flood a 9600-baud link
            self.stop()
            return
        vv = speed_byte(m.pan_speeds_deg, min(abs(dp), cap_p)) if pd else 1
        ww = speed_byte(m.tilt_speeds_deg, min(abs(dt), cap_t)) if td else 1
        key = (pd, td, vv, ww)
        if key == self._last_drive and self._session is not None and self._session.busy("pt"):
            self._check()
            return  # the same drive is already on its way or running
        self._last_drive, self._last_move = key, None
        self._send("PanTiltDrive", codec.pan_tilt_drive(self._session.address if self._session else 1,
                                                        vv, ww, pd, td), "pt")

    def stop(self) -> None:
        """Stop pan/tilt (and zoom if it is moving). Safe half-open; never raises for a dead device."""
        if self.closed or self._session is None or self._dead is not None:
            return
        if self._failure is not None:  # the I/O failed: straight onto the port, no session rules
            try:
                self._write_stop()
            except Exception as exc:  # noqa: BLE001 - never raises for a dead device
                log.warning("%s: stop: %s", self.name, exc)
            return
        addr = self._session.address
        try:
            self._last_drive, self._last_move = ("stop",), None
            self._send("PanTiltDrive stop", codec.pan_tilt_stop(addr), "pt")
            if self._zooming:
                self._zooming = False
                self._send("Zoom stop", codec.zoom_stop(addr), "zoom")
        except DeviceError as exc:
            log.warning("%s: stop: %s", self.name, exc)

    def home(self) -> None:
        self._last_drive = self._last_move = None
        self._send("Home", codec.home(self._session.address), "pt")

    def zoom_to(self, fraction: float) -> None:
        """Zoom 0 (wide) .. 1 (optical tele end) by Zoom Direct."""
        f = max(0.0, min(1.0, float(fraction)))
        self._zooming = False
        self._send("Zoom direct", codec.zoom_direct(self._session.address, round(f * self.model.zoom_max)), "zoom")

    def zoom_rate(self, speed: float) -> None:
        """Variable zoom: -1 (widen at top speed) .. +1 (tele at top speed); 0 stops."""
        m, addr = self.model, self._session.address
        if abs(speed) < 1e-3:
            self._zooming = False
            self._send("Zoom stop", codec.zoom_stop(addr), "zoom")
            return
        p = round(m.zoom_speed_min + min(1.0, abs(speed)) * (m.zoom_speed_max - m.zoom_speed_min))
        self._zooming = True
        build = codec.zoom_tele if speed > 0 else codec.zoom_wide
        self._send("Zoom variable", build(addr, p), "zoom")

    # ---- focus and pan-tilt limits (sheet 5, 8) ----------------------------------------
    def focus_far(self, speed: int | None = None) -> None:
        """Drive the focus toward far until focus_stop(); `speed` 0..7 or None (standard). Needs manual focus."""
        self._send("Focus far", codec.focus_far(self._session.address, speed), "focus")

    def focus_near(self, speed: int | None = None) -> None:
        self._send("Focus near", codec.focus_near(self._session.address, speed), "focus")

    def focus_stop(self) -> None:
        self._send("Focus stop", codec.focus_stop(self._session.address), "focus")

    def focus_to(self, fraction: float) -> None:
        """Manual focus to 0 (far end) .. 1 (the model's near end) by Focus Direct."""
        if not math.isfinite(fraction):
            raise ValueError(f"{self.name}: focus fraction must be a finite number, got {fraction}")
        m = self.model
        f = max(0.0, min(1.0, float(fraction)))
        self._send("Focus direct", codec.focus_direct(self._session.address,
                                                      round(m.focus_far + f * (m.focus_near - m.focus_far))), "focus")

    def auto_focus(self, on: bool) -> None:
        """Auto focus on, or manual (which focus_far/near/to need: the camera refuses them under AF)."""
        self._send("Focus auto" if on else "Focus manual", codec.focus_auto(self._session.address, bool(on)),
                   "focus mode")

    def focus_one_push(self) -> None:
        """One-push AF: focus once now, then stay in manual."""
        self._send("Focus one push", codec.focus_one_push(self._session.address), "focus")

    def set_pan_tilt_limits(self, pan_min: float, pan_max: float, tilt_min: float, tilt_max: float) -> None:
        """Narrow where the head may go (REP-103 radians) with the camera's own Pan-tiltLimitSet.

        VISCA +pan is right, so the REP-103 pan_min (rightmost) is the UpRight corner's pan.
        """
        if not pan_min < pan_max or not tilt_min < tilt_max:
            raise ValueError(f"{self.name}: limits need pan_min < pan_max and tilt_min < tilt_max, got pan "
                             f"{pan_min}..{pan_max}, tilt {tilt_min}..{tilt_max}")
        right, top = self._clamp(pan_min, tilt_max)
        left, bottom = self._clamp(pan_max, tilt_min)
        addr = self._session.address
        self._send("LimitSet UpRight", codec.pan_tilt_limit_set(addr, True, right, top), "limit up")
        self._send("LimitSet DownLeft", codec.pan_tilt_limit_set(addr, False, left, bottom), "limit down")

    def clear_pan_tilt_limits(self) -> None:
        """Back to the full mechanical range (Pan-tiltLimitClear of both corners)."""
        addr = self._session.address
        self._send("LimitClear UpRight", codec.pan_tilt_limit_clear(addr, True), "limit up")
        self._send("LimitClear DownLeft", codec.pan_tilt_limit_clear(addr, False), "limit down")

    def _close(self) -> None:
        """Cancel what runs and stop, written straight to the port (no waiting for answers), then release."""
        try:
            if self._session is not None and self._dead is None and self._port is not None:
                self._write_stop()
        except Exception as exc:  # noqa: BLE001 - close never raises for a dead device
            log.warning("%s: could not send stop on close: %s", self.name, exc)
        finally:
            self._release()

    def _write_stop(self) -> None:
        """IF_Clear, pan-tilt stop and zoom stop, written straight to the port (no waiting for answers)."""
        s, addr = self._session, self._session.address
        stop = [codec.if_clear(addr), codec.pan_tilt_stop(addr), codec.zoom_stop(addr)]
        kinds = ["setting", "command", "command"]
        with self._lock:
            for pkt, kind in zip(stop, kinds):
                if self.ip:
                    s.seq = 0 if s.seq >= codec.SEQ_MAX else s.seq + 1
                    pkt = codec.ip_encode(codec.PT_SETTING if kind == "setting" else codec.PT_COMMAND, s.seq, pkt)
                self._port.write(pkt)


ViscaCamera = ViscaPanTilt  # the name a camera person looks for
