"""Sans-I/O MAVLink PWM core: bytes and the time in, the board's messages and bytes to send out.

It owns every rule of the link (sheet sections 2, 3, 5, 6, 9) so the driver
only mixes velocities into pulses and folds telemetry into a `BaseState`:

- the handshake: our heartbeat, the board's first vehicle heartbeat (not
  INITIALISING) within `connect_timeout`, message streams, the configured
  mode and arming each confirmed by COMMAND_ACK (one retry), the armed
  heartbeat, and for `method: servo` a DO_SET_SERVO per output to prove the
  outputs are ours before anything moves;
- which messages count: the target system (or the first vehicle heard when
  target_system is 0), its autopilot component, never a GCS, gimbal or
  companion on the same system; the board's MAVLink version, answered in kind;
- keep-alive: our heartbeat every `heartbeat_period`, the current pulses
  every `refresh_period` (RC overrides time out on the board);
- the watchdog: board heartbeat silent for `heartbeat_timeout` -> neutral,
  held until the next command after the board is back (and, with
  `reconnect`, its mode and arming put back);
- a refused DO_SET_SERVO at run time is a recorded error: neutral goes out
  and nothing else is refreshed.

It never reads, writes or sleeps and takes no lock: `feed(data, now) ->
events`, `poll(now) -> bytes`, `next_deadline`, and the command methods,
which return their bytes for the caller to write at once (so a stop is never
followed by an older command still queued). Whoever runs it serialises the
calls.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Callable, Generator

from core.errors import DeviceError, DeviceTimeout
from drivers.mavlink_pwm import models
from drivers.mavlink_pwm.board_scale import SPEED_PARAMS, BoardScale, param_names
from drivers.mavlink_pwm.codec import MavCodec
from drivers.line_noise import NoiseReport
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.telemetry import BoardStatus

log = logging.getLogger(__name__)

ARM_REASON_WAIT = 0.25  # s after a refused arming for the STATUSTEXT saying why (ArduPilot: 1.7 ms after the ACK)
PREARM_REPORT_WAIT = 1.5  # s for a first SYS_STATUS saying whether the board reports its pre-arm checks
PREARM_PROGRESS = 5.0  # s between "waiting for the pre-arm checks" lines

SERVO_HINT = ("; DO_SET_SERVO only works on outputs whose SERVOn_FUNCTION is 0 (or 1, 51-66): set the motor "
              "outputs' functions to 0, or use method: rc-override with an ArduPilot skid-steer setup")


@dataclass(frozen=True)
class BoardLost:
    """The board's heartbeat was silent for `silent` s: neutral went out."""

    timestamp: float
    silent: float


@dataclass(frozen=True)
class BoardBack:
    """The board's heartbeat is back; neutral is held until the next command."""

    timestamp: float


@dataclass(frozen=True)
class Ready:
    """The handshake finished: the board is in the configured mode and armed, the pulses are neutral."""

    timestamp: float


@dataclass(frozen=True)
class Failed:
    """The handshake or the link failed for good; `error` says why (also kept in `session.error`)."""

    timestamp: float
    error: DeviceError


@dataclass
class _Wait:
    """What the handshake waits for: `until()` true, or the clock reaching `deadline`."""

    until: Callable[[], bool]
    deadline: float


_Script = Generator[_Wait, bool, None]


class MavlinkPwmSession:
    """The companion-computer side of one MAVLink link to a PWM motor board."""

    def __init__(self, config: MavlinkPwmConfig, codec: MavCodec | None = None, name: str = "mavlink-pwm",
                 where: str = "") -> None:
        self.config = config
        self.codec = codec or MavCodec(config.source_system, config.source_component)
        self.name = name
        self.where = where or config.port
        self.status = BoardStatus()
        self.target = config.target_system
        self.wire = 2
        self.foreign: dict[tuple[int, int], int] = {}
        self.acks: dict[int, tuple[int, float]] = {}
        self.statustext: list[str] = []
        self.statustext_count = 0  # every STATUSTEXT heard, so a wait can tell a new one from the last five
        self.scale: BoardScale | None = None  # the board's own scale (ArduPilot parameters), read at open
        self.bytes_in = 0
        self.neutral = self._neutral()
        self.pulses: dict[int, int] = dict(self.neutral)
        self.lost = False
        self.ready = False
        self.error: DeviceError | None = None
        self._lost_drive_logged = False
        self._bad_logged = 0
        self._junk_logged = 0
        self.noise = NoiseReport(name, log, what="garbage bytes (corrupt or unauthenticated MAVLink frames)")
        self._next_hb = 0.0
        self._next_refresh = 0.0
        self._now = -math.inf
        self._out = bytearray()
        self._events: list[object] = []
        self._script: _Script | None = None
        self._wait: _Wait | None = None

    # ---- lifecycle -------------------------------------------------------------------
    def start(self, now: float) -> None:
        """Begin the handshake; its progress comes with feed()/poll(), its end as `Ready` or `Failed`."""
        self._now = max(self._now, now)
        self._script = self._handshake()
        self._resume(None)

    @property
    def done(self) -> bool:
        """The handshake is over: ready, or failed (see `error`)."""
        return self.ready or self.error is not None

    # ---- bytes in --------------------------------------------------------------------
    def feed(self, data: bytes, now: float) -> list[object]:
        """Decode `data`: returns the target board's messages (pymavlink objects, COMMAND_ACKs excepted)
        and the session's own events since the last call (`BoardLost`, `BoardBack`, `Ready`, `Failed`)."""
        self._now = max(self._now, now)
        events, self._events = self._events, []
        if data:
            self.bytes_in += len(data)
            for msg in self.codec.feed(data):
                if self._route(msg, now):
                    events.append(msg)
        self._step_script(now)
        events += self._events
        self._events = []
        return events

    def _route(self, msg: Any, now: float) -> bool:
        """Whether `msg` is the target board's telemetry; heartbeats and ACKs also update the session."""
        kind = msg.get_type()
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if kind == "HEARTBEAT" and self.target == 0 and msg.type not in models.NON_VEHICLE_TYPES \
                and msg.autopilot != models.MAV_AUTOPILOT_INVALID:
            self.target = src
            log.info("%s: locked onto vehicle system %s", self.name, src)
        if src != self.target:
            if (src, comp) not in self.foreign:
                log.warning("%s: ignoring MAVLink from system %s component %s (the board is system %s)",
                            self.name, src, comp, self.target or "(not yet known)")
            self.foreign[(src, comp)] = self.foreign.get((src, comp), 0) + 1
            return False
        if kind == "HEARTBEAT":
            tc = self.config.target_component
            if (tc and comp != tc) or msg.type in models.NON_VEHICLE_TYPES:
                return False  # a gimbal, camera or companion on the same system: not the board's state
            self._on_heartbeat(msg, now)
        elif kind == "COMMAND_ACK":
            tgt = getattr(msg, "target_system", 0)
            if tgt in (0, self.config.source_system):
                self._on_ack(int(msg.command), int(msg.result), now)
            return False
        elif kind == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
            self.statustext = (self.statustext + [text.rstrip("\x00")])[-5:]
            self.statustext_count += 1
        elif kind == "SYS_STATUS":
            self.status.on_sys_status(msg)
        elif kind == "PARAM_VALUE":
            self.status.on_param_value(msg)
            return False
        return True

    def _on_heartbeat(self, m: Any, now: float) -> None:
        st = self.status
        st.heard_at = now
        st.armed = bool(m.base_mode & models.MODE_FLAG_SAFETY_ARMED)
        st.custom_mode = int(m.custom_mode)
        st.system_status = int(m.system_status)
        st.mav_type = int(m.type)
        st.autopilot = int(m.autopilot)
        st.mavlink_version = int(m.mavlink_version)
        if self.lost:
            self.lost = False
            self.pulses = dict(self.neutral)
            self._events.append(BoardBack(now))
            log.info("%s: board system %s is back; holding neutral until the next drive()", self.name,
                     self.target)  # INFO: the loop reports a silent base once, its return at INFO (SafetyStop naming it), docs/readme/reliability.md
            if self.config.reconnect and self.ready:
                self._rearm()
        wire = getattr(m, "wire_version", 2)
        if wire != self.wire:
            self.wire = wire
            self.codec.force_v1 = wire == 1
            if wire == 1 and self.codec.signing:
                log.error("%s: the board speaks MAVLink 1, which cannot be signed; set its SERIALn_PROTOCOL to 2",
                          self.name)
            else:
                log.info("%s: board speaks MAVLink %d; answering in kind", self.name, wire)

    def _on_ack(self, command: int, result: int, now: float) -> None:
        self.acks[command] = (result, now)
        if result in (models.RESULT_ACCEPTED, models.RESULT_IN_PROGRESS) or self.error is not None:
            return
        name = models.MAV_RESULTS.get(result, str(result))
        if command == models.CMD_DO_SET_SERVO and self.ready:
            self._fail(DeviceError(f"{self.name}: the board refused DO_SET_SERVO ({name}){SERVO_HINT}"), now)
        elif self.ready:
            log.error("%s: the board answered command %s with %s", self.name, command, name)

    # ---- bytes out -------------------------------------------------------------------
    def poll(self, now: float) -> bytes:
        """Heartbeat, board watchdog, pulse refresh and handshake steps that are due; the bytes to send."""
        self._now = max(self._now, now)
        cfg = self.config
        if now >= self._next_hb:
            self._heartbeat(now)
        heard = self.status.heard_at
        if heard is not None:
            silent = now - heard
            if not self.lost and silent > cfg.heartbeat_timeout:
                self.lost = True
                self._lost_drive_logged = False
                self._events.append(BoardLost(now, silent))
                log.info("%s: no heartbeat from board system %s for %.1f s; motors to neutral",
                         self.name, self.target, silent)  # INFO: the loop reports a silent base once (SafetyStop naming it), docs/readme/reliability.md
                self._send_pulses(now)
        if now >= self._next_refresh and self.error is None:  # after an error only the failure's neutral goes out
            self._send_pulses(now)
        bad = self.codec.bad_frames + self.codec.rejected
        junk = self.codec.garbage_bytes
        if bad > self._bad_logged or junk > self._junk_logged:  # once per burst, however many frames it hits
            self.noise.skipped(max(1, junk - self._junk_logged), now)
            self._bad_logged, self._junk_logged = bad, junk
        self.noise.poll(now)
        self._step_script(now)
        return self.take()

    def take(self) -> bytes:
        """Hand over (and forget) every byte queued so far."""
        data = bytes(self._out)
        self._out.clear()
        return data

    @property
    def next_deadline(self) -> float | None:
        """When poll() must next run: at once with bytes queued, else the next heartbeat, refresh or timeout."""
        if self._out:
            return self._now
        times = [self._next_hb]
        if self.error is None:
            times.append(self._next_refresh)
        if self.status.heard_at is not None and not self.lost:
            times.append(self.status.heard_at + self.config.heartbeat_timeout)
        if self._wait is not None:
            times.append(self._wait.deadline)
        return min(times)

    # ---- commands ----------------------------------------------------------------------
    def set_pulses(self, pulses: dict[int, int], now: float) -> bytes:
        """`pulses` (channel -> us) to write now, refreshed from then on; b"" (neutral held) while the board is
        lost or the link failed. Returned, not queued, so a later stop() can never be followed by them."""
        self._now = max(self._now, now)
        if self.lost or self.error is not None:
            if self.lost and not self._lost_drive_logged:
                log.info("%s: board heartbeat lost, holding neutral instead of %s", self.name, pulses)  # INFO: the loop reports a silent base once (SafetyStop naming it), docs/readme/reliability.md
                self._lost_drive_logged = True
            return b""
        self.pulses = dict(pulses)
        return self._pulse_bytes(now)

    def stop(self, now: float) -> bytes:
        """Neutral on every motor channel, returned for an urgent write (and refreshed from now on)."""
        self._now = max(self._now, now)
        self.pulses = dict(self.neutral)
        return self._pulse_bytes(now)

    def disarm(self) -> bytes:
        """COMMAND_LONG disarm (close() sends it after the neutral pulses)."""
        return self.codec.command_long_bytes(self.target, self.config.target_component,
                                             models.CMD_COMPONENT_ARM_DISARM, (0.0,))

    # ---- the handshake -----------------------------------------------------------------
    def _handshake(self) -> _Script:
        cfg = self.config
        self._heartbeat(self._now)
        if not (yield _Wait(self._board_ready, self._now + cfg.connect_timeout)):
            raise DeviceTimeout(self.connect_problem())
        st = self.status
        log.info("%s: board system %s type %s autopilot %s mode %s %s on %s", self.name, self.target,
                 st.mav_type, st.autopilot, st.custom_mode, "armed" if st.armed else "disarmed", self.where)
        self._request_streams()
        if cfg.mixing == "board" and cfg.board_scale and st.autopilot == models.MAV_AUTOPILOT_ARDUPILOTMEGA:
            yield from self._read_scale()
        if cfg.mode is not None and st.custom_mode != cfg.mode:
            yield from self._command(models.CMD_DO_SET_MODE,
                                     (float(models.MODE_FLAG_CUSTOM_MODE_ENABLED), float(cfg.mode)),
                                     f"mode {models.ROVER_MODES.get(cfg.mode, cfg.mode)}")
        if cfg.arm and not st.armed and not cfg.force_arm and cfg.prearm_timeout > 0:
            yield from self._wait_prearm()
        if cfg.arm and not st.armed:
            force = float(models.ARM_FORCE_MAGIC) if cfg.force_arm else 0.0
            yield from self._command(models.CMD_COMPONENT_ARM_DISARM, (1.0, force), "arming")
            if not (yield _Wait(lambda: self.status.armed,
                                self._now + cfg.command_timeout + 2 * cfg.heartbeat_period)):
                raise DeviceError(f"{self.name}: the board accepted arming but its heartbeat never showed "
                                  f"it armed; last board messages: {self.statustext}")
        if cfg.method == "servo":  # prove the outputs are ours before anything moves
            for ch, us in self.neutral.items():
                yield from self._command(models.CMD_DO_SET_SERVO, (float(ch), float(us)),
                                         f"DO_SET_SERVO on output {ch}")
        self._send_pulses(self._now)
        self.ready = True
        self._events.append(Ready(self._now))

    def _read_scale(self) -> _Script:
        """Ask the board for its RC, output and speed-scale parameters; drive by them (board_scale.py)."""
        cfg = self.config
        names = (param_names(cfg.throttle.channel) + param_names(cfg.steering.channel)
                 + param_names(cfg.left.channel, output=True) + SPEED_PARAMS)
        params = self.status.params
        for attempt in range(2):
            missing = [n for n in names if n not in params]
            for n in missing:
                self._out += self.codec.param_request_read_bytes(self.target, cfg.target_component, n)
            if (yield _Wait(lambda: all(n in params for n in names), self._now + cfg.param_timeout)):
                break
        try:
            scale = BoardScale.from_params(params, cfg.throttle.channel, cfg.steering.channel, cfg.left.channel,
                                           cfg.right.channel)
        except KeyError as exc:
            log.warning("%s: the board did not report %s within %.1f s; driving by the configured throttle and "
                        "steering calibration instead of the board's own scale", self.name, exc.args[0],
                        cfg.param_timeout)
            return
        except ValueError as exc:
            raise DeviceError(f"{self.name}: the board's parameters give no usable scale: {exc}; fix them on the "
                              "board, or set board_scale: false and calibrate throttle/steering here") from None
        self.scale = scale
        self.neutral = {cfg.throttle.channel: scale.throttle.trim, cfg.steering.channel: scale.steering.trim}
        self.pulses = dict(self.neutral)
        log.info("%s: driving by the board's own scale: %s", self.name, scale.describe())

    def _wait_prearm(self) -> _Script:
        """Wait, with progress, until the board's pre-arm checks pass (SYS_STATUS), up to prearm_timeout."""
        cfg, st = self.config, self.status
        if not st.prearm_reported:
            yield _Wait(lambda: st.prearm_reported, self._now + PREARM_REPORT_WAIT)
        if not st.prearm_reported or st.prearm_good:
            return  # a board that does not report them: arming will tell
        start = self._now
        deadline = start + cfg.prearm_timeout
        log.info("%s: the board's pre-arm checks are not passing yet; waiting up to %.0f s", self.name,
                 cfg.prearm_timeout)
        while not st.prearm_good:
            if self._now >= deadline:
                raise DeviceTimeout(f"{self.name}: the board's pre-arm checks did not pass within "
                                    f"{cfg.prearm_timeout:.0f} s (prearm_timeout); last board messages: "
                                    f"{self.statustext or 'none'}; fix what they say, wait longer, or "
                                    "force_arm: true")
            if not (yield _Wait(lambda: st.prearm_good, min(deadline, self._now + PREARM_PROGRESS))):
                last = f"; the board says: {self.statustext[-1]}" if self.statustext else ""
                log.info("%s: waiting for the board's pre-arm checks (%.0f s of %.0f s)%s", self.name,
                         self._now - start, cfg.prearm_timeout, last)
        log.info("%s: pre-arm checks passed after %.1f s", self.name, self._now - start)

    def _command(self, command: int, params: tuple[float, ...], what: str) -> _Script:
        """A COMMAND_LONG confirmed by its ACK; one retry; a refusal is a clear error, with the board's reason
        (ArduPilot sends it as a STATUSTEXT just after a refused arming's ACK, so that is waited for)."""
        cfg = self.config
        for attempt in range(2):
            self.acks.pop(command, None)
            self._out += self.codec.command_long_bytes(self.target, cfg.target_component, command, params)
            texts = self.statustext_count
            if (yield _Wait(lambda: command in self.acks, self._now + cfg.command_timeout)):
                result = self.acks[command][0]
                if result == models.RESULT_ACCEPTED:
                    return
                if command == models.CMD_COMPONENT_ARM_DISARM and self.statustext_count == texts:
                    yield _Wait(lambda: self.statustext_count > texts, self._now + ARM_REASON_WAIT)
                hint = SERVO_HINT if command == models.CMD_DO_SET_SERVO else ""
                raise DeviceError(f"{self.name}: board refused {what}: {models.MAV_RESULTS.get(result, result)}"
                                  f"{hint}; last board messages: {self.statustext or 'none'}")
            log.warning("%s: no COMMAND_ACK for %s (attempt %d)", self.name, what, attempt + 1)
        raise DeviceTimeout(f"{self.name}: no COMMAND_ACK for {what} within {cfg.command_timeout} s (twice); "
                            f"is the board system {self.target} component {cfg.target_component}?")

    def _step_script(self, now: float) -> None:
        w = self._wait
        if w is None:
            return
        if w.until():
            self._resume(True)
        elif now >= w.deadline:
            self._resume(False)

    def _resume(self, value: bool | None) -> None:
        """Run the handshake to its next wait (several steps may be satisfied already)."""
        while self._script is not None:
            try:
                w = self._script.send(value)
            except StopIteration:
                self._script = self._wait = None
                return
            except DeviceError as exc:
                self._script = self._wait = None
                self._fail(exc, self._now)
                return
            self._wait = w
            if w.until():
                value = True
            elif self._now >= w.deadline:
                value = False
            else:
                return

    def _board_ready(self) -> bool:
        st = self.status
        return st.heard_at is not None and st.custom_mode != models.ROVER_MODE_INITIALISING

    def connect_problem(self) -> str:
        """Why no board answered, from what did arrive: the likeliest fix first."""
        cfg, url, c = self.config, self.where, self.codec
        head = (f"{self.name}: no heartbeat from board system {cfg.target_system or '(any)'} on {url} "
                f"within {cfg.connect_timeout} s")
        if self.status.heard_at is not None:
            return f"{head}: it kept reporting INITIALISING; wait for the board to finish booting"
        if self.foreign:
            heard = ", ".join(f"system {s} component {k}" for s, k in sorted(self.foreign))
            return (f"{head}: heard only {heard}; set target_system to the board's MAV_SYSID "
                    f"(or 0 for the first vehicle heard)")
        if c.rejected:
            also = "" if c.signing else ", or is the board signing and we are not"
            return (f"{head}: {c.rejected} frames failed the signature check; is signing set up "
                    f"on the board with the same key{also}?")
        if self.bytes_in and not c.frames:
            return (f"{head}: {self.bytes_in} bytes arrived but no valid MAVLink frame; wrong baud rate "
                    f"(now {cfg.baud}; telemetry radios use 57600) or not a MAVLink port?")
        if self.bytes_in:
            return f"{head}: MAVLink arrived but no vehicle heartbeat"
        return (f"{head}: nothing arrived; check the cable, the port name, the baud rate and that the "
                f"board's SERIALn_PROTOCOL is MAVLink (over UDP use udpin: to listen or udpout: to reach it)")

    # ---- internals -----------------------------------------------------------------------
    def _neutral(self) -> dict[int, int]:
        cfg = self.config
        chans = (cfg.left, cfg.right) if cfg.mixing == "host" else (cfg.throttle, cfg.steering)
        return {c.channel: c.neutral_us for c in chans}

    def _heartbeat(self, now: float) -> None:
        self._out += self.codec.heartbeat_bytes()
        self._next_hb = now + self.config.heartbeat_period

    def _pulse_bytes(self, now: float) -> bytes:
        cfg = self.config
        pulses = self.neutral if self.lost else self.pulses
        self._next_refresh = now + cfg.refresh_period
        if cfg.method == "rc-override":
            return self.codec.rc_override_bytes(self.target, cfg.target_component, pulses)
        return b"".join(self.codec.command_long_bytes(self.target, cfg.target_component, models.CMD_DO_SET_SERVO,
                                                      (float(ch), float(us))) for ch, us in pulses.items())

    def _send_pulses(self, now: float) -> None:
        self._out += self._pulse_bytes(now)

    def _request_streams(self) -> None:
        cfg = self.config
        if cfg.stream_rate_hz <= 0:
            return
        interval = 1.0 / cfg.stream_rate_hz
        ids = [models.MSG_SERVO_OUTPUT_RAW, models.MSG_SYS_STATUS, models.MSG_BATTERY_STATUS,
               models.MSG_DISTANCE_SENSOR, models.MSG_ATTITUDE]
        if cfg.pose_source != "dead-reckoning":
            ids.append(models.MSG_LOCAL_POSITION_NED)
        for mid in ids:  # ACKs are not awaited: a board that cannot stream one still drives
            self._out += self.codec.set_message_interval_bytes(self.target, cfg.target_component, mid, interval)

    def _rearm(self) -> None:
        """After a loss: put mode and arming back as the handshake left them (ACKs are checked as they come)."""
        cfg, st = self.config, self.status
        if cfg.mode is not None and st.custom_mode != cfg.mode:
            self._out += self.codec.command_long_bytes(self.target, cfg.target_component, models.CMD_DO_SET_MODE,
                                                       (1.0, float(cfg.mode)))
        if cfg.arm and not st.armed:
            force = float(models.ARM_FORCE_MAGIC) if cfg.force_arm else 0.0
            self._out += self.codec.command_long_bytes(self.target, cfg.target_component,
                                                       models.CMD_COMPONENT_ARM_DISARM, (1.0, force))

    def _fail(self, error: DeviceError, now: float) -> None:
        if self.error is not None:
            return
        self.error = error
        log.error("%s", error)
        self.pulses = dict(self.neutral)
        self._send_pulses(now)  # neutral wherever the port still works
        self._events.append(Failed(now, error))
