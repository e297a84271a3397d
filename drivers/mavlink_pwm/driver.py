"""The MAVLink PWM motor board as a `DriveBase`: handshake, heartbeat, arming, PWM refresh, watchdog.

One protocol core, two ways to run (docs/design.md "Time and I/O"): with no
`pump`, open() starts a reader thread that blocks on the link (0.05 s at a
time), feeds the codec and sends what is due by the clock; with a `pump`
(lockstep simulation) there are no threads, waits call pump() and the runner
calls poll(now) once per step. Heartbeats, PWM refreshes and the lost-board
watchdog all run from that one place, so a hung loop also stops the
heartbeat (sheet section 9).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from typing import Any, Callable

from drivers.clock import Clock
from drivers.errors import DeviceError, DeviceTimeout, PortError
from drivers.interfaces import DriveBase
from drivers.mavlink_pwm import mixer, models
from drivers.mavlink_pwm.codec import MavCodec, key_from_secret, signing_timestamp
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.link import ByteLink, MavutilLink, PortLink
from drivers.mavlink_pwm.telemetry import Telemetry
from drivers.transport import Port, open_port
from drivers.types import BaseState, DeviceInfo, DriveLimits

log = logging.getLogger(__name__)

SERVO_HINT = ("; DO_SET_SERVO only works on outputs whose SERVOn_FUNCTION is 0 (or 1, 51-66): set the motor "
              "outputs' functions to 0, or use method: rc-override with an ArduPilot skid-steer setup")
READ_SLICE = 0.05  # s: the reader thread's longest block, so stop and close are prompt


def read_signing_key(config: MavlinkPwmConfig) -> bytes | None:
    """The signing key from the file or environment variable the config names (never from the config)."""
    if config.signing_key_file:
        try:
            with open(os.path.expanduser(config.signing_key_file), encoding="utf-8") as f:
                text = f.read()
        except OSError as exc:
            raise DeviceError(f"signing_key_file {config.signing_key_file}: cannot read ({exc.strerror})") from exc
        where = config.signing_key_file
    elif config.signing_key_env:
        text = os.environ.get(config.signing_key_env, "")
        if not text.strip():
            raise DeviceError(f"signing_key_env: environment variable {config.signing_key_env} is not set")
        where = "$" + config.signing_key_env
    else:
        return None
    try:
        return key_from_secret(text)
    except ValueError as exc:
        raise DeviceError(f"{where}: {exc}") from exc


class MavlinkPwmBase(DriveBase):
    """A skid-steer base behind an ArduPilot Rover or a small MAVLink PWM board."""

    def __init__(self, config: MavlinkPwmConfig, clock: Clock, port: Port | None = None,
                 pump: Callable[[], None] | None = None, name: str | None = None) -> None:
        super().__init__(name or "mavlink-pwm")
        self.config = config
        self.clock = clock
        self._given_port = port
        self._pump = pump
        self._link: ByteLink | None = None
        self._codec = MavCodec(config.source_system, config.source_component)
        self._tel = Telemetry(config)
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._target = config.target_system
        self._pulses: dict[int, int] = self._neutral()
        self._next_hb = 0.0
        self._next_refresh = 0.0
        self._lost = False
        self._lost_drive_logged = False
        self._error: BaseException | None = None
        self._acks: dict[int, tuple[int, float]] = {}
        self._foreign: dict[tuple[int, int], int] = {}
        self._bytes_in = 0
        self._bad_logged = 0
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._wire = 2

    # ---- lifecycle -----------------------------------------------------------
    def _open(self) -> None:
        cfg = self.config
        key = read_signing_key(cfg)
        if key is not None:
            self._codec.setup_signing(key, cfg.signing_link_id, signing_timestamp(time.time()))
        if self._given_port is not None:
            self._link = PortLink(self._given_port)
        elif cfg.is_connection_string:
            self._link = MavutilLink(cfg.port, cfg.source_system, cfg.source_component)
        else:
            self._link = PortLink(open_port(cfg.port, baudrate=cfg.baud, timeout=READ_SLICE))
        try:
            self._handshake()
        except BaseException:
            self._link.close()
            raise
        if self._pump is None:
            self._thread = threading.Thread(target=self._reader, name=f"{self.name}-reader", daemon=True)
            self._thread.start()

    def _handshake(self) -> None:
        cfg = self.config
        with self._lock:
            self._send_heartbeat(self.clock.now())
        if not self._wait(self._board_ready, cfg.connect_timeout):
            raise DeviceTimeout(self._connect_problem())
        st = self._tel.status
        log.info("%s: board system %s type %s autopilot %s mode %s %s on %s", self.name, self._target,
                 st.mav_type, st.autopilot, st.custom_mode, "armed" if st.armed else "disarmed", self._link.url)
        self._request_streams()
        if cfg.mode is not None and st.custom_mode != cfg.mode:
            self._command(models.CMD_DO_SET_MODE, (float(models.MODE_FLAG_CUSTOM_MODE_ENABLED), float(cfg.mode)),
                          f"mode {models.ROVER_MODES.get(cfg.mode, cfg.mode)}")
        if cfg.arm and not st.armed:
            force = float(models.ARM_FORCE_MAGIC) if cfg.force_arm else 0.0
            self._command(models.CMD_COMPONENT_ARM_DISARM, (1.0, force), "arming")
            if not self._wait(lambda: self._tel.status.armed, cfg.command_timeout + 2 * cfg.heartbeat_period):
                raise DeviceError(f"{self.name}: the board accepted arming but its heartbeat never showed "
                                  f"it armed; last board messages: {self._tel.statustext}")
        if cfg.method == "servo":  # prove the outputs are ours before anything moves
            for ch, us in self._neutral().items():
                self._command(models.CMD_DO_SET_SERVO, (float(ch), float(us)), f"DO_SET_SERVO on output {ch}")
        with self._lock:
            self._send_pulses(self.clock.now())

    def _board_ready(self) -> bool:
        st = self._tel.status
        return st.heard_at is not None and st.custom_mode != models.ROVER_MODE_INITIALISING

    def _connect_problem(self) -> str:
        cfg, url = self.config, self._link.url
        head = f"{self.name}: no heartbeat from board system {cfg.target_system or '(any)'} on {url} " \
               f"within {cfg.connect_timeout} s"
        if self._tel.status.heard_at is not None:
            return f"{head}: it kept reporting INITIALISING; wait for the board to finish booting"
        if self._foreign:
            heard = ", ".join(f"system {s} component {c}" for s, c in sorted(self._foreign))
            return (f"{head}: heard only {heard}; set target_system to the board's SYSID_THISMAV "
                    f"(or 0 for the first vehicle heard)")
        if self._codec.rejected:
            return (f"{head}: {self._codec.rejected} frames failed the signature check; is signing set up "
                    f"on the board with the same key{'' if self._codec.signing else ', or is the board signing and we are not'}?")
        if self._bytes_in and not self._codec.frames:
            return (f"{head}: {self._bytes_in} bytes arrived but no valid MAVLink frame; wrong baud rate "
                    f"(now {cfg.baud}; telemetry radios use 57600) or not a MAVLink port?")
        if self._bytes_in:
            return f"{head}: MAVLink arrived but no vehicle heartbeat"
        return (f"{head}: nothing arrived; check the cable, the port name, the baud rate and that the "
                f"board's SERIALn_PROTOCOL is MAVLink (over UDP use udpin: to listen or udpout: to reach it)")

    def _release(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        with self._lock:
            link = self._link
            if link is None:
                return
            try:
                if self.config.disarm_on_close and self._error is None:
                    self._write(self._codec.command_long_bytes(
                        self._target, self.config.target_component, models.CMD_COMPONENT_ARM_DISARM, (0.0,)))
            except PortError:
                pass
            link.close()
            self._link = None

    # ---- DriveBase -----------------------------------------------------------
    def _check_failed(self) -> None:
        self._raise_error()

    def _drive(self, v: float, w: float) -> None:
        # DriveBase.drive() checked closed, the link, finiteness (NaN used to become full speed) and the limits
        if not self._opened:
            raise DeviceError(f"{self.name}: drive() before open()")
        with self._lock:
            if self._lost:
                if not self._lost_drive_logged:
                    log.warning("%s: board heartbeat lost, holding neutral instead of v=%.2f w=%.2f",
                                self.name, v, w)
                    self._lost_drive_logged = True
                return
            self._pulses = self._mix(v, w)
            self._tel.commanded = (v, w)
            if self._link is not None:
                self._send_pulses(self.clock.now())

    def stop(self) -> None:
        with self._lock:
            self._pulses = self._neutral()
            self._tel.commanded = (0.0, 0.0)
            if self._link is not None and self._error is None:
                try:
                    self._send_pulses(self.clock.now())
                except PortError as exc:
                    self._error = exc

    def _state_now(self) -> BaseState:
        self._raise_error()
        with self._lock:
            return self._tel.snapshot(self.clock.now(), self._extra())

    def poll(self, now: float) -> None:
        """Lockstep: drain the link, update state, send what is due."""
        self._raise_error()
        if self._link is None:
            return
        with self._lock:
            try:
                self._process(self._link.read_available(), now)
                self._tick(now)
            except PortError as exc:
                self._fail(exc)
                raise

    def wait_for(self, predicate: Callable[[BaseState], bool], timeout: float) -> BaseState | None:
        """The first state satisfying `predicate` within `timeout` s (clock s in lockstep), or None."""
        if self._pump is not None:
            ok = self._wait(lambda: predicate(self._tel.snapshot(self.clock.now(), {})), timeout)
            return self.state() if ok else None
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                st = self.state()
                if predicate(st):
                    return st
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)

    @property
    def info(self) -> DeviceInfo:
        st = self._tel.status
        return DeviceInfo(kind="mavlink-pwm", model=f"MAV_TYPE {st.mav_type} / MAV_AUTOPILOT {st.autopilot}",
                          firmware=f"MAVLink {self._wire}", port=self._link.url if self._link else self.config.port,
                          details={"system": self._target, "component": self.config.target_component,
                                   "mixing": self.config.mixing, "method": self.config.method,
                                   "signed": self._codec.signing})

    @property
    def limits(self) -> DriveLimits:
        cfg = self.config
        return DriveLimits(max_v=cfg.max_v, max_w=cfg.max_w, wheel_base=cfg.wheel_base)

    # ---- mixing ----------------------------------------------------------------
    def _neutral(self) -> dict[int, int]:
        cfg = self.config
        chans = (cfg.left, cfg.right) if cfg.mixing == "host" else (cfg.throttle, cfg.steering)
        return {c.channel: c.neutral_us for c in chans}

    def _mix(self, v: float, w: float) -> dict[int, int]:
        cfg = self.config
        if cfg.mixing == "host":
            lu, ru = mixer.mix(v, w, cfg.wheel_base, cfg.left, cfg.right)
            return {cfg.left.channel: lu, cfg.right.channel: ru}
        tu, su = mixer.board_channels(v, w, cfg.throttle, cfg.steering)
        return {cfg.throttle.channel: tu, cfg.steering.channel: su}

    # ---- the core: called with the lock held --------------------------------------
    def _write(self, data: bytes) -> None:
        self._link.write(data)

    def _send_heartbeat(self, now: float) -> None:
        self._write(self._codec.heartbeat_bytes())
        self._next_hb = now + self.config.heartbeat_period

    def _send_pulses(self, now: float) -> None:
        cfg = self.config
        pulses = self._neutral() if self._lost else self._pulses
        if cfg.method == "rc-override":
            self._write(self._codec.rc_override_bytes(self._target, cfg.target_component, pulses))
        else:
            for ch, us in pulses.items():
                self._write(self._codec.command_long_bytes(self._target, cfg.target_component,
                                                           models.CMD_DO_SET_SERVO, (float(ch), float(us))))
        self._next_refresh = now + cfg.refresh_period

    def _tick(self, now: float) -> None:
        cfg = self.config
        if now >= self._next_hb:
            self._send_heartbeat(now)
        heard = self._tel.status.heard_at
        if heard is not None:
            silent = now - heard
            if not self._lost and silent > cfg.heartbeat_timeout:
                self._lost = True
                self._lost_drive_logged = False
                self._tel.commanded = (0.0, 0.0)
                log.error("%s: no heartbeat from board system %s for %.1f s; motors to neutral",
                          self.name, self._target, silent)
                self._send_pulses(now)
            elif self._lost and silent <= cfg.heartbeat_timeout:
                self._lost = False
                self._pulses = self._neutral()
                log.warning("%s: board system %s is back; holding neutral until the next drive()",
                            self.name, self._target)
                if cfg.reconnect:
                    self._rearm()
        if now >= self._next_refresh and self._error is None:  # after an error only _fail's neutral goes out
            self._send_pulses(now)
        bad = self._codec.bad_frames + self._codec.rejected
        if bad > self._bad_logged:
            log.warning("%s: skipped %d corrupt or unauthenticated MAVLink frames (%d garbage bytes) so far",
                        self.name, bad, self._codec.garbage_bytes)
            self._bad_logged = bad

    def _rearm(self) -> None:
        """After a loss: put mode and arming back as open() left them (ACKs are checked as they come)."""
        cfg, st = self.config, self._tel.status
        if cfg.mode is not None and st.custom_mode != cfg.mode:
            self._write(self._codec.command_long_bytes(self._target, cfg.target_component, models.CMD_DO_SET_MODE,
                                                       (1.0, float(cfg.mode))))
        if cfg.arm and not st.armed:
            self._write(self._codec.command_long_bytes(self._target, cfg.target_component,
                                                       models.CMD_COMPONENT_ARM_DISARM,
                                                       (1.0, float(models.ARM_FORCE_MAGIC) if cfg.force_arm else 0.0)))

    def _process(self, data: bytes, now: float) -> None:
        if not data:
            return
        self._bytes_in += len(data)
        for msg in self._codec.feed(data):
            self._route(msg, now)
        self._cond.notify_all()

    def _route(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if kind == "HEARTBEAT" and self._target == 0 and msg.type not in models.NON_VEHICLE_TYPES \
                and msg.autopilot != models.MAV_AUTOPILOT_INVALID:
            self._target = src
            log.info("%s: locked onto vehicle system %s", self.name, src)
        if src != self._target:
            if (src, comp) not in self._foreign:
                log.warning("%s: ignoring MAVLink from system %s component %s (the board is system %s)",
                            self.name, src, comp, self._target or "(not yet known)")
            self._foreign[(src, comp)] = self._foreign.get((src, comp), 0) + 1
            return
        if kind == "HEARTBEAT":
            tc = self.config.target_component
            if (tc and comp != tc) or msg.type in models.NON_VEHICLE_TYPES:
                return  # a gimbal, camera or companion on the same system: not the board's state
            wire = getattr(msg, "wire_version", 2)
            if wire != self._wire:
                self._wire = wire
                self._codec.force_v1 = wire == 1
                if wire == 1 and self._codec.signing:
                    log.error("%s: the board speaks MAVLink 1, which cannot be signed; set its "
                              "SERIALn_PROTOCOL to 2", self.name)
                else:
                    log.info("%s: board speaks MAVLink %d; answering in kind", self.name, wire)
        if kind == "COMMAND_ACK":
            tgt = getattr(msg, "target_system", 0)
            if tgt in (0, self.config.source_system):
                self._on_ack(int(msg.command), int(msg.result), now)
            return
        self._tel.handle(msg, now)

    def _on_ack(self, command: int, result: int, now: float) -> None:
        self._acks[command] = (result, now)
        if result != models.RESULT_ACCEPTED and result != models.RESULT_IN_PROGRESS and self._error is None:
            name = models.MAV_RESULTS.get(result, str(result))
            if command == models.CMD_DO_SET_SERVO:
                self._fail(DeviceError(f"{self.name}: the board refused DO_SET_SERVO ({name}){SERVO_HINT}"))
            else:
                log.error("%s: the board answered command %s with %s", self.name, command, name)

    def _command(self, command: int, params: tuple[float, ...], what: str) -> None:
        """Send a COMMAND_LONG and wait for its ACK; one retry; a refusal is a clear error."""
        cfg = self.config
        for attempt in range(2):
            with self._lock:
                self._acks.pop(command, None)
                self._write(self._codec.command_long_bytes(self._target, cfg.target_component, command, params))
            if self._wait(lambda: command in self._acks, cfg.command_timeout):
                result = self._acks[command][0]
                if result == models.RESULT_ACCEPTED:
                    return
                hint = SERVO_HINT if command == models.CMD_DO_SET_SERVO else ""
                raise DeviceError(f"{self.name}: board refused {what}: {models.MAV_RESULTS.get(result, result)}"
                                  f"{hint}; last board messages: {list(self._tel.statustext) or 'none'}")
            log.warning("%s: no COMMAND_ACK for %s (attempt %d)", self.name, what, attempt + 1)
        raise DeviceTimeout(f"{self.name}: no COMMAND_ACK for {what} within {cfg.command_timeout} s (twice); "
                            f"is the board system {self._target} component {cfg.target_component}?")

    def _request_streams(self) -> None:
        cfg = self.config
        if cfg.stream_rate_hz <= 0:
            return
        interval = 1.0 / cfg.stream_rate_hz
        ids = [models.MSG_SERVO_OUTPUT_RAW, models.MSG_SYS_STATUS, models.MSG_BATTERY_STATUS,
               models.MSG_DISTANCE_SENSOR, models.MSG_ATTITUDE]
        if cfg.pose_source != "dead-reckoning":
            ids.append(models.MSG_LOCAL_POSITION_NED)
        with self._lock:
            for mid in ids:  # ACKs are not awaited: a board that cannot stream one still drives
                self._write(self._codec.set_message_interval_bytes(self._target, cfg.target_component, mid,
                                                                   interval))

    def _wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Service the link until `predicate()` holds or `timeout` clock seconds pass."""
        deadline = self.clock.now() + timeout
        while True:
            with self._lock:
                if predicate():
                    return True
            if self.clock.now() >= deadline:
                return False
            if self._pump is not None:
                self._pump()
                data = self._link.read_available()
            elif self._thread is not None and self._thread.is_alive():
                with self._cond:
                    self._cond.wait(READ_SLICE)
                continue
            else:
                data = self._link.read(min(READ_SLICE, max(0.0, deadline - self.clock.now())))
            with self._lock:
                now = self.clock.now()
                self._process(data, now)
                self._tick(now)

    def _reader(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._link.read(READ_SLICE)
                with self._lock:
                    now = self.clock.now()
                    self._process(data, now)
                    self._tick(now)
            except PortError as exc:
                self._fail(exc)
                return
            except Exception as exc:  # never die silently with the motors running
                log.exception("%s: reader failed", self.name)
                self._fail(DeviceError(f"{self.name}: reader failed: {exc}"))
                return

    def _fail(self, exc: BaseException) -> None:
        with self._lock:
            if self._error is None:
                if not str(exc).startswith(self.name):
                    exc = type(exc)(f"{self.name}: {exc}") if isinstance(exc, DeviceError) else exc
                self._error = exc
                log.error("%s", exc)
            try:  # neutral wherever the port still works
                self._pulses = self._neutral()
                if self._link is not None:
                    self._send_pulses(self.clock.now())
            except PortError:
                pass
            self._cond.notify_all()

    def _raise_error(self) -> None:
        err = self._error
        if err is not None:
            cls = type(err) if isinstance(err, DeviceError) else DeviceError
            raise cls(str(err)) from err

    def _extra(self) -> dict[str, Any]:
        c = self._codec
        return {"lost": self._lost, "bad_frames": c.bad_frames, "garbage_bytes": c.garbage_bytes,
                "rejected_frames": c.rejected, "foreign_messages": sum(self._foreign.values()),
                "pulses": dict(self._pulses), "system": self._target}
