"""The Pioneer base driver: SI units and state over the P2OS session, run by an injected runner.

The protocol (handshake with baud fall-back, session set-up, keep-alive,
watchdogs, reconnect with back-off) is `drivers.p2os.session.P2OSSession`,
a sans-I/O core. Who waits is the runner's business (drivers.runner): a
`ThreadedRunner` on a robot (the default), a `LockstepRunner` in simulation,
chosen by whoever assembles the robot and passed in as a factory. This
class converts m/s and rad/s to the protocol's units, turns SIPs into
`BaseState` with the robot's parameter set, and reports failures.

Safety: `stop()` goes out through `send_urgent`, before anything queued,
and drops queued motion commands; it never waits for a write or a handler.
When the runner records a failure, its `on_failure` hook writes the stop
straight onto the port at once (if it still takes bytes), and so does any
later `stop()`.
A SIP gap longer than `stale_after` commands a stop; one longer than
`lost_after` marks the base lost (drive() raises DeviceTimeout, or a
re-handshake with back-off starts when the config asks); a dead port is
recorded by the runner and re-raised as a `PortFailed` naming the device;
a caller that stops calling drive() for `command_timeout` gets the base
stopped, because our own PULSEs would otherwise keep the firmware's
watchdog from ever firing.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from core.clock import Clock
from core.errors import DeviceError, DeviceTimeout, PortError
from drivers.interfaces import DriveBase, Speaker
from drivers.p2os.config import P2OSConfig
from drivers.p2os.models import MODELS, PioneerModel, model_for
from drivers.p2os.session import (Connected, Encoders, Failed, Lost, P2OSSession, Ready, RobotConfig, SetBaud,
                                  SipReceived)
from drivers.p2os.state import StateTracker
from drivers.runner import Runner, RunnerFactory, ThreadedRunner
from drivers.transport import Port, open_port
from core.types import BaseState, DeviceInfo, DriveLimits

log = logging.getLogger(__name__)

# CONFIG fields worth a line in `robot check`
_CHECK_FIELDS = ("watchdog", "sip_cycle", "trans_vel_top", "rot_vel_top", "front_bumps", "rear_bumps",
                 "host_baud", "autobaud")
READ_TIMEOUT = 0.05  # s, the reader thread's longest block, so close() stays prompt
MOTION = "motion"  # write-queue key: a newer motion command replaces a queued one; a stop drops them


class P2OS(DriveBase, Speaker):
    """A Pioneer 2/3 base (or MobileSim / AMRISim / the fake) as a DriveBase."""

    name = "p2os"

    def __init__(self, config: P2OSConfig, clock: Clock, port: Port | None = None,
                 runner: RunnerFactory = ThreadedRunner, name: str | None = None) -> None:
        super().__init__(name)
        self.config = config
        self.clock = clock
        self._port_in = port
        self._make_runner = runner
        self._port: Port | None = None
        self._owns_port = False
        self._runner: Runner | None = None
        self._session: P2OSSession | None = None
        self._state = BaseState(timestamp=clock.now(), motors_enabled=False)
        self._tracker: StateTracker | None = None
        self._model: PioneerModel = MODELS["p3dx-sh"]
        self._identity: dict[str, str] = {}
        self._robot_config: dict[str, Any] = {}
        self._encoders: tuple[int, int] | None = None
        self._baud = config.baud
        self._error: BaseException | None = None
        self._limits = DriveLimits(max_v=config.max_speed, max_w=config.max_turn_rate)
        self._reopen_at: float | None = None  # a dead port is re-opened then (reconnect: true)
        self._backoff = config.reconnect_backoff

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
        return self._reopen_at is not None or (self._session is not None and self._session.lost)

    def _check_failed(self) -> None:
        runner = self._runner
        if runner is not None and runner.failure is not None:  # the root cause first, then the session's verdict
            if isinstance(runner.failure, PortError) and self.config.reconnect and self._opened and not self._closed:
                self._reopen()  # a pulled cable with reconnect on: the base is lost until it is back
                return
            runner.check()
        if self._error is not None:
            raise self._error

    def _reopen(self) -> None:
        """Re-open a port that died, at most once per back-off; never blocks (the new session handshakes)."""
        now = self.clock.now()
        if self._reopen_at is None:
            log.error("%s: %s; reconnecting in %.1f s", self.name, self._runner.failure, self._backoff)
            self._reopen_at = now + self._backoff
            if self._owns_port and self._port is not None:
                self._port.close()
            return
        if now < self._reopen_at:
            return
        if not self._owns_port:  # someone else's port (a test's pty): nothing to re-open
            self._reopen_at = None
            self._runner.check()
        self._runner.close()
        try:
            self._port = open_port(self.config.port, baudrate=self._baud, timeout=READ_TIMEOUT)
        except PortError as exc:
            self._backoff = min(self._backoff * 2.0, self.config.reconnect_backoff_max)
            self._reopen_at = now + self._backoff
            log.warning("%s: reconnect failed (%s); next try in %.1f s", self.name, exc, self._backoff)
            return
        self._reopen_at = None
        self._backoff = self.config.reconnect_backoff
        self._start_runner(reconnecting=True)

    def _state_now(self) -> BaseState:
        return self._state

    def _drive(self, v: float, w: float) -> None:
        if not self._opened:
            raise DeviceError(f"{self.name}: drive() before open()")
        runner, session = self._runner, self._session
        if runner is None or session is None or self._reopen_at is not None:
            return  # no port right now (reconnecting): nothing to command
        a, b = self._native(v, w)
        with runner.lock:
            data = session.command(a, b, self.clock.now())
        runner.send(data, key=MOTION)  # b"" while lost or handshaking: nothing to command
        self._check_failed()

    def stop(self) -> None:
        """Zero motion, now, ahead of anything queued; never waits, never raises (half-open or dead port)."""
        runner, session = self._runner, self._session
        if runner is None or session is None or runner.closed:
            return
        data = session.stop_bytes()  # no lock: a stop must not wait for the reader's handler
        if data:
            session.note_sent(self.clock.now())
            if runner.failure is not None:  # the threads are gone: straight onto the port if it still writes
                runner.write_direct(data)
            else:
                runner.send_urgent(data, supersedes=MOTION)

    def poll(self, now: float) -> None:
        """Lockstep service (the runner drains the port, feeds the session, sends what is due)."""
        if self._closed or not self._opened or self._runner is None:
            return
        self._runner.poll(now)
        self._check_failed()

    # ---- lifecycle -------------------------------------------------------
    def _open(self) -> None:
        if self._port_in is not None:
            self._port, self._owns_port = self._port_in, False
        else:
            self._port = open_port(self.config.port, baudrate=self._baud, timeout=READ_TIMEOUT)
            self._owns_port = True
        try:
            self._connect()
        except BaseException:
            self._release()  # a failed open() must not keep the serial port locked
            raise

    def _start_runner(self, reconnecting: bool = False) -> None:
        port = self._port
        assert port is not None
        self._session = P2OSSession(self.config, name=self.name, url=port.url, serial="://" not in port.url,
                                    reconnecting=reconnecting)
        self._runner = self._make_runner(self._session, port, self.clock, name=self.name, on_events=self._on_events)
        self._stop_on_failure(self._runner, self._session.stop_bytes)  # the stop goes out as the thread dies
        self._runner.start()

    def _connect(self) -> None:
        cfg = self.config
        self._error = None
        self._start_runner()
        n = len(self._session.plan)
        bound = n * cfg.sync_tries * (3 * cfg.sync_timeout + 0.5) + cfg.config_timeout + cfg.lost_after + 5.0
        session = self._session
        if not self._runner.wait(lambda: session.is_open or self._error is not None, bound):
            raise DeviceTimeout(f"{self.name}: {self.url} did not finish the P2OS handshake within {bound:.0f} s")
        self._check_failed()

    def _release(self) -> None:
        runner, session = self._runner, self._session
        if runner is not None:
            if session is not None and not runner.closed and runner.failure is None:
                runner.send(session.close_bytes())  # after the stop close() sent first
            runner.close()
        if self._owns_port and self._port is not None:
            self._port.close()
        self._port = None

    # ---- events from the session (the runner calls this with its lock held) ----
    def _on_events(self, events: list, now: float) -> None:
        for ev in events:
            if isinstance(ev, SipReceived):
                if self._tracker is None:
                    self._tracker = StateTracker(self._model)
                    self._apply_bumper_counts()
                extra = {"encoders": self._encoders} if self._encoders is not None else None
                self._state = self._tracker.update(ev.sip, now, extra)
            elif isinstance(ev, Encoders):
                self._encoders = (ev.left, ev.right)
            elif isinstance(ev, RobotConfig):
                self._robot_config = dict(ev.fields)
                self._apply_bumper_counts()
                self._apply_limits()
            elif isinstance(ev, SetBaud):
                self._runner.set_baudrate(ev.baud)
            elif isinstance(ev, Connected):
                self._connected(ev)
            elif isinstance(ev, Ready):
                self._apply_limits()
            elif isinstance(ev, Lost):
                if ev.retry_at is None:
                    self._error = ev.error
            elif isinstance(ev, Failed):
                self._error = ev.error

    def _connected(self, ev: Connected) -> None:
        cfg = self.config
        self._identity = dict(ev.identity)
        if ev.baud is not None:
            self._baud = ev.baud
        self._tracker = None
        self._robot_config = {}
        self._model = MODELS[cfg.model.lower()] if cfg.model else model_for(self._identity.get("subclass", ""))
        reported = self._identity.get("subclass", "")
        if cfg.model and reported and model_for(reported).subclass != self._model.subclass:
            # wrong conversion factors scale odometry, speeds and sonar ranges: say so loudly
            log.warning("%s: base.model forces the %s parameter set, but the robot says it is a %s; odometry, "
                        "speeds and sonar ranges will be scaled wrongly (set base.model to %s, or leave it out)",
                        self.name, self._model.subclass, reported, model_for(reported).subclass)

    def _is_serial(self) -> bool:
        return "://" not in self.url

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

    def _apply_bumper_counts(self) -> None:
        if self._tracker is not None and self._robot_config:
            fb, rb = self._robot_config.get("front_bumps"), self._robot_config.get("rear_bumps")
            # 0 is an answer: no ring fitted (AMRISim's p3dx), so no bumpers, and the bumperless ranger stop
            if fb is not None:
                self._tracker.front_bumpers = int(fb)
            if rb is not None:
                self._tracker.rear_bumpers = int(rb)

    def _native(self, v: float, w: float) -> tuple[int, int]:
        """m/s and rad/s to the protocol's units: VEL mm/s + RVEL deg/s, or VEL2 wheel bytes (sheet section 7)."""
        m = self._model
        if self.config.drive_command == "vel2":
            half = w / m.diff_conv  # mm/s: R = v + w/DiffConv, L = v - w/DiffConv
            return round((v * 1000.0 - half) / m.vel2_divisor), round((v * 1000.0 + half) / m.vel2_divisor)
        return round(v * 1000.0), round(math.degrees(w))

    # ---- Speaker: tunes on the controller's buzzer -------------------------
    def say(self, phrase: str) -> None:
        """A Pioneer has no voice: play the tune that goes with the phrase (drivers.p2os.tunes)."""
        self.play(phrase)

    def play(self, sound: str) -> None:
        from drivers.p2os.codec import encode_say
        from drivers.p2os.tunes import tune_for

        self._check_not_closed()
        self._check_failed()
        if self._runner is not None:
            self._runner.send(encode_say(tune_for(sound)))


P2osBase = P2OS  # the name robot/assemble.py's driver table uses
