"""The Kobuki driver: units and state over the sans-I/O `KobukiSession`, run by an injected runner.

The protocol's timing (silence until the base speaks, identity requests,
keep-alive refresh, link-loss and command watchdogs) lives in
`drivers.kobuki.session`; who waits for the port is the runner's business
(`drivers.runner`: a reader thread on a robot, lockstep in simulation),
chosen by whoever builds the driver (docs/design.md, "Drivers"). This module
turns velocities into base-control units and feedback into a `BaseState`
(odometry, bumpers, cliffs, battery) and edge events.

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

from core.clock import Clock
from core.errors import DeviceFailed, DeviceTimeout, PortError, ProtocolError
from drivers.interfaces import DriveBase, Speaker
from drivers.kobuki import codec, models
from drivers.kobuki.config import KobukiConfig
from drivers.kobuki.feedback import (BUMPER_CENTRE, BUMPER_LEFT, BUMPER_RIGHT, CLIFF_CENTRE, CLIFF_LEFT,
                                     CLIFF_RIGHT, OVER_CURRENT_LEFT, OVER_CURRENT_RIGHT, WHEEL_DROP_LEFT,
                                     WHEEL_DROP_RIGHT, Feedback, unique_id_text)
from drivers.kobuki.odometry import Odometry
from drivers.kobuki.session import KobukiSession
from drivers.runner import Runner, RunnerFactory, ThreadedRunner
from drivers.transport import Port, open_port
from core.types import BaseState, DeviceInfo, DriveLimits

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
    """A Kobuki base (also its speaker: tones and the firmware's sound sequences).

    `runner` makes the runner for the session and the port: `ThreadedRunner`
    (default, hardware) or `drivers.runner.lockstep(pump)` in simulation.
    """

    name = "kobuki"

    def __init__(self, config: KobukiConfig, clock: Clock, port: Port | None = None,
                 runner: RunnerFactory = ThreadedRunner, name: str | None = None) -> None:
        super().__init__(name)
        self.config = config
        self.clock = clock
        self._port = port
        self._own_port = port is None
        self._make_runner = runner
        self._runner: Runner | None = None
        self.session = self._new_session()
        self._odom = Odometry(models.WHEEL_BASE, models.METRES_PER_TICK, use_gyro=config.heading == "gyro")
        self._lock = threading.RLock()  # the driver's state; the runner's lock guards the session
        self._stop_evt = threading.Event()
        self._reconnected = threading.Event()
        self._reconnecting = False
        self._reconnect_thread: threading.Thread | None = None
        self._failure_stopped: BaseException | None = None
        self._state = BaseState(timestamp=0.0, pose_source="odometry")
        self._hw = self._fw = None
        self._udid: tuple[int, int, int] | None = None
        self._gains = None
        self._last_bits: dict[str, int] = {}
        self._events: list[KobukiEvent] = []

    def _new_session(self) -> KobukiSession:
        cfg = self.config
        return KobukiSession(cfg.feedback_timeout, cfg.command_timeout, cfg.refresh_interval, cfg.identity_timeout,
                             self.name)

    # ---- lifecycle ----------------------------------------------------------
    def _open(self) -> None:
        cfg = self.config
        self._stop_evt.clear()  # open() may be retried after a failed attempt
        if self._own_port:
            self._port = open_port(cfg.port, baudrate=cfg.baud, timeout=cfg.read_timeout)
        self.session = self._new_session()
        try:
            self._start_runner(self._port)
            if not self._runner.wait(lambda: self.session.packets > 0, cfg.open_timeout):
                if self.session.bytes_seen:
                    raise DeviceTimeout(
                        f"{self.name} on {self._port.url}: received {self.session.bytes_seen} bytes in "
                        f"{cfg.open_timeout} s but no valid Kobuki packet: wrong baud rate (a Kobuki runs at 115200 "
                        f"8N1, config has {cfg.baud}) or not a Kobuki on this port?")
                raise DeviceTimeout(
                    f"{self.name} on {self._port.url}: no feedback within {cfg.open_timeout} s (a Kobuki streams "
                    f"50 packets/s from power-on): is it switched on, is the USB cable in, is this the right port?")
            self._send(lambda now: self.session.request_identity(now))
            if not self._runner.wait(lambda: self._udid is not None, cfg.identity_timeout):
                log.warning("%s: no version/unique-id reply within %.1f s; going on without them",
                            self.name, cfg.identity_timeout)
            self._check_firmware()
            self._send(lambda now: self.session.stop(now), key="base")
        except BaseException:
            self._release()
            raise
        log.info("%s: open on %s (%s)", self.name, self._port.url, self.info.firmware or "firmware unknown")

    def _start_runner(self, port: Port) -> None:
        runner = self._make_runner(self.session, port, self.clock, name=self.name, on_events=self._on_events)
        self._runner = runner
        self._stop_on_failure(runner, self._failure_stop_bytes)  # the stop goes out as the thread dies
        runner.start()

    def _release(self) -> None:
        self._stop_evt.set()
        t = self._reconnect_thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout=2.0)
        runner = self._runner
        if runner is not None:
            runner.close()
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

    def poll(self, now: float) -> None:
        """One lockstep step of the runner (a threaded runner services itself: nothing to do)."""
        self._check_not_closed()
        if self._runner is not None:
            self._runner.poll(now)

    # ---- failures and reconnecting ------------------------------------------------
    def _check_failed(self) -> None:
        """A failed runner: stop the base where the port still writes, then re-raise (or reconnect)."""
        runner = self._runner
        if runner is None or runner.failure is None:
            return
        exc = runner.failure
        if self._failure_stopped is not exc:
            self._failure_stopped = exc
            self._stop_directly()
            if self._may_reconnect(exc):
                self._start_reconnect()
        if self._reconnecting:
            return  # state() keeps the last state (alive False); drive() sends nothing
        runner.check()

    def _stop_directly(self) -> None:
        """The runner's threads are gone: write the stop on the port ourselves if it still takes bytes."""
        self._runner.write_direct(self._failure_stop_bytes())

    def _failure_stop_bytes(self) -> bytes:
        with self._runner.lock:
            return self.session.stop(self.clock.now())

    def _may_reconnect(self, exc: BaseException) -> bool:
        return self.config.reconnect and self._own_port and self._opened and isinstance(exc, PortError)

    def _start_reconnect(self) -> None:
        self._reconnecting = True
        self._reconnected.clear()
        self._reconnect_thread = threading.Thread(target=self._reconnect, name=f"{self.name}-reconnect", daemon=True)
        self._reconnect_thread.start()

    def _reconnect(self) -> None:
        """Reopen config.port with doubling back-off until it works or the driver is closed."""
        wait = 0.2
        old, port = self._runner, self._port
        old.close()
        if port is not None:
            port.close()
        while not self._stop_evt.wait(wait):
            try:
                port = open_port(self.config.port, baudrate=self.config.baud, timeout=self.config.read_timeout)
            except PortError as exc:
                log.info("%s: reconnect failed (%s); next try in %.1f s", self.name, exc, wait)
                wait = min(wait * 2.0, self.config.reconnect_max_interval)
                continue
            with old.lock, self._lock:
                self._port = port
                self.session.restart(self.clock.now())
                self._odom.rebase()
            self._start_runner(port)
            self._reconnecting = False
            self._reconnected.set()
            log.info("%s: reconnected to %s", self.name, self.config.port)  # the loss was the report: recovery at INFO
            return

    # ---- events from the session (the runner's thread, runner.lock held) --------------
    def _on_events(self, events: list, now: float) -> None:
        for ev in events:
            if isinstance(ev, Feedback):
                self._handle(ev, now)

    def _handle(self, fb: Feedback, now: float) -> None:
        if fb.hardware_version is not None:
            self._hw = fb.hardware_version
        if fb.firmware_version is not None:
            self._fw = fb.firmware_version
        if fb.unique_id is not None:
            self._udid = fb.unique_id
        if fb.controller is not None:
            self._gains = fb.controller
        if fb.core is None:
            return
        core = fb.core
        with self._lock:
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

    # ---- writes -----------------------------------------------------------------------
    def _send(self, make: Callable[[float], bytes], key: str | None = None) -> None:
        """Build bytes from the session (under the runner's lock) and queue them on the runner."""
        runner = self._runner
        with runner.lock:
            data = make(self.clock.now())
        runner.send(data, key=key)

    # ---- DriveBase -------------------------------------------------------------
    def _drive(self, v: float, w: float) -> None:
        cfg = self.config  # DriveBase.drive() checked closed, the runner, finiteness and the limits
        outer = abs(v) + abs(w) * models.WHEEL_BASE / 2.0
        if outer > cfg.max_speed:  # keep the arc, slow down so no wheel exceeds the limit
            v, w = v * cfg.max_speed / outer, w * cfg.max_speed / outer
        speed, radius = codec.base_control_from_velocity(v, w, models.WHEEL_BASE)
        if self._runner is None or self._reconnecting:  # not open, or nothing to write to
            return
        self._send(lambda now: self.session.drive(speed, radius, now), key="base")  # a stop while no feedback

    def stop(self) -> None:
        """Zero speed before anything queued; on a failed runner, straight onto the port if it still writes."""
        runner = self._runner
        if runner is None or runner.closed or self._reconnecting:
            return
        if runner.failure is not None:
            self._stop_directly()
            return
        with runner.lock:
            data = self.session.stop(self.clock.now())
        runner.send_urgent(data, supersedes="base")

    def _state_now(self) -> BaseState:
        return self._state

    def wait_until(self, predicate: Callable[[BaseState], bool], timeout: float) -> bool:
        """Block until predicate(newest state) holds or `timeout` s pass (lockstep: pumps the simulation).

        For bench commands and tests; the control loop never blocks on it.
        While reconnecting it keeps waiting (the state is the last one heard).
        """
        self._check_not_closed()
        deadline = self.clock.now() + timeout
        while True:
            self._check_failed()
            left = deadline - self.clock.now()
            if self._reconnecting:
                if predicate(self._state):
                    return True
                if left <= 0:
                    return False
                self._reconnected.wait(min(0.05, left))
                continue
            try:
                return self._runner.wait(lambda: predicate(self._state), max(0.0, left))
            except DeviceFailed:
                if not self._may_reconnect(self._runner.failure):
                    raise

    def events(self) -> list[KobukiEvent]:
        """Bumper/cliff/wheel-drop/button edges since the last call (newest last, at most 100 kept)."""
        with self._lock:
            out, self._events = self._events, []
        return out

    @property
    def alive(self) -> bool:
        """True while valid feedback keeps arriving within `feedback_timeout` (and the runner is healthy)."""
        runner = self._runner
        return runner is not None and runner.failure is None and self.session.alive

    @property
    def packets(self) -> int:
        """Feedback packets with core sensor data heard since open()."""
        return self.session.packets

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
        self._check_failed()
        seq = codec.SOUND_SEQUENCES.get(sound)
        if seq is None:
            log.warning("%s: no sound %r (have %s); playing 'button'", self.name, sound,
                        ", ".join(codec.SOUND_SEQUENCES))
            seq = codec.SOUND_SEQUENCES["button"]
        self._sound(codec.encode_sound_sequence(seq))

    def beep(self, frequency: float, duration: float) -> None:
        """One tone: `frequency` in Hz, `duration` in s (the firmware takes 1..255 ms)."""
        self._check_not_closed()
        self._check_failed()
        self._sound(codec.encode_sound(frequency, duration))

    def _sound(self, data: bytes) -> None:
        if self._runner is not None and not self._reconnecting:
            self._runner.send(data)


Kobuki = KobukiBase  # short alias
