"""The MAVLink PWM motor board as a `DriveBase`: mixing and telemetry over `MavlinkPwmSession`.

The handshake, heartbeat, arming, PWM refresh and lost-board watchdog live in
the sans-I/O session (`drivers.mavlink_pwm.session`); an injected runner
(`drivers.runner`: threads on a robot, lockstep in simulation) feeds it and
sends what it says is due, so a hung runner also stops the heartbeat (sheet
section 9). This module mixes (v, w) into pulses and folds the board's
messages into a `BaseState`.
"""

from __future__ import annotations

import logging
import os
import time
from typing import Any, Callable

from core.clock import Clock
from core.errors import DeviceError, DeviceTimeout
from drivers.interfaces import DriveBase
from drivers.mavlink_pwm import mixer
from drivers.mavlink_pwm.codec import key_from_secret, signing_timestamp
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.link import MavutilLink
from drivers.mavlink_pwm.session import BoardLost, MavlinkPwmSession
from drivers.mavlink_pwm.board_scale import BoardMixer
from drivers.mavlink_pwm.telemetry import Telemetry
from drivers.runner import Runner, RunnerFactory, ThreadedRunner
from drivers.transport import Port, open_port
from core.types import BaseState, DeviceInfo, DriveLimits

log = logging.getLogger(__name__)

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
    """A skid-steer base behind an ArduPilot Rover or a small MAVLink PWM board.

    `runner` makes the runner for the session and the link: `ThreadedRunner`
    (default, hardware) or `drivers.runner.lockstep(pump)` in simulation.
    """

    def __init__(self, config: MavlinkPwmConfig, clock: Clock, port: Port | None = None,
                 runner: RunnerFactory = ThreadedRunner, name: str | None = None) -> None:
        super().__init__(name or "mavlink-pwm")
        self.config = config
        self.clock = clock
        self._given_port = port
        self._make_runner = runner
        self._runner: Runner | None = None
        self._port: Any = None
        self.session = MavlinkPwmSession(config, name=self.name)
        self._tel = Telemetry(config, status=self.session.status)
        self._failure_stopped: BaseException | None = None
        self._board_mixer: BoardMixer | None = None  # the board's own scale, when it gave one at open

    # ---- lifecycle -----------------------------------------------------------
    def _open(self) -> None:
        cfg = self.config
        key = read_signing_key(cfg)
        if self._given_port is not None:
            port = self._given_port
        elif cfg.is_connection_string:
            port = MavutilLink(cfg.port, cfg.source_system, cfg.source_component, timeout=READ_SLICE)
        else:
            port = open_port(cfg.port, baudrate=cfg.baud, timeout=READ_SLICE)
        self._port = port
        self.session = MavlinkPwmSession(cfg, name=self.name, where=port.url)
        self._tel = Telemetry(cfg, status=self.session.status)
        if key is not None:
            self.session.codec.setup_signing(key, cfg.signing_link_id, signing_timestamp(time.time()))
        try:
            runner = self._make_runner(self.session, port, self.clock, name=self.name, on_events=self._on_events)
            self._runner = runner
            self._stop_on_failure(runner, self._failure_neutral_bytes)  # neutral goes out as the thread dies
            with runner.lock:
                self.session.start(self.clock.now())
            runner.start()  # our first heartbeat goes out at once
            if not runner.wait(lambda: self.session.done, self._handshake_budget()):
                raise DeviceTimeout(f"{self.name}: the handshake with the board on {port.url} did not finish")
            if self.session.error is not None:
                raise self.session.error
            self._use_board_scale()
        except BaseException:
            self._release()
            raise

    def _handshake_budget(self) -> float:
        """The longest the session's own timeouts can add up to (it fails on time by itself; this only bounds)."""
        cfg = self.config
        commands = 2 + len(self.session.neutral)  # mode, arming, one DO_SET_SERVO per output
        return (cfg.connect_timeout + 2 * cfg.command_timeout * commands + cfg.command_timeout
                + 2 * cfg.heartbeat_period + 2 * cfg.param_timeout + cfg.prearm_timeout + 3.0)

    def _use_board_scale(self) -> None:
        """Mix by the board's own scale and read its outputs back by it (dead reckoning), if it gave one."""
        scale, cfg = self.session.scale, self.config
        if scale is None:
            self._board_mixer = None
            return
        self._board_mixer = BoardMixer(scale, cfg.wheel_base, max_v=cfg.max_v, max_w=cfg.max_w)
        with self._runner.lock:
            self._tel.use_output_calibration(scale.output_calibration(cfg.left.channel),
                                             scale.output_calibration(cfg.right.channel))

    def _release(self) -> None:
        runner, port = self._runner, self._port
        if runner is not None:
            if self.config.disarm_on_close and runner.failure is None and self.session.error is None \
                    and self.session.ready:
                runner.send(self.session.disarm())  # after the neutral that stop() sent first
            runner.close()  # what is queued goes out (bounded), then the threads stop
        if port is not None:
            port.close()

    def poll(self, now: float) -> None:
        """One lockstep step of the runner (a threaded runner services itself: nothing to do)."""
        if self._runner is not None:
            self._runner.poll(now)

    # ---- failures ---------------------------------------------------------------
    def _check_failed(self) -> None:
        """A failed runner: neutral where the port still writes, then `DeviceFailed`; a refused DO_SET_SERVO."""
        runner = self._runner
        if runner is None:
            return
        exc = runner.failure
        if exc is not None:
            if self._failure_stopped is not exc:
                self._failure_stopped = exc
                self._neutral_directly()
            runner.check()
        err = self.session.error
        if err is not None and self._opened:
            raise type(err)(str(err)) from err

    def _neutral_directly(self) -> None:
        """The runner's threads are gone: write neutral on the port ourselves if it still takes bytes."""
        self._runner.write_direct(self._failure_neutral_bytes())

    def _failure_neutral_bytes(self) -> bytes:
        with self._runner.lock:
            return self.session.stop(self.clock.now())

    # ---- events from the session (the runner's thread, runner.lock held) -------------
    def _on_events(self, events: list, now: float) -> None:
        for ev in events:
            if hasattr(ev, "get_type"):
                self._tel.handle(ev, now)
            elif isinstance(ev, BoardLost):
                self._tel.commanded = (0.0, 0.0)

    # ---- DriveBase -----------------------------------------------------------
    def _drive(self, v: float, w: float) -> None:
        # DriveBase.drive() checked closed, the runner, finiteness (NaN used to become full speed) and the limits
        runner = self._runner
        if not self._opened or runner is None:
            raise DeviceError(f"{self.name}: drive() before open()")
        pulses = self._mix(v, w)
        bm = self._board_mixer
        if bm is not None:  # what these pulses really give on the board (whole percents), for dead reckoning
            cfg = self.config
            v, w = bm.scale.speeds(pulses[cfg.throttle.channel], pulses[cfg.steering.channel], cfg.wheel_base)
        with runner.lock:
            data = self.session.set_pulses(pulses, self.clock.now())
            if data:
                self._tel.advance(self.clock.now())  # the old speed up to now, the new one from now on
                self._tel.commanded = (v, w)
        runner.send(data, key="pulses")

    def stop(self) -> None:
        """Neutral before anything queued (a queued drive is dropped); on a failed runner, straight onto the port."""
        runner = self._runner
        if runner is None or runner.closed:
            return
        if runner.failure is not None:
            self._neutral_directly()
            return
        with runner.lock:
            data = self.session.stop(self.clock.now())
            self._tel.advance(self.clock.now())
            self._tel.commanded = (0.0, 0.0)
        if self._board_mixer is not None:
            self._board_mixer.reset()
        runner.send_urgent(data, supersedes="pulses")

    def _state_now(self) -> BaseState:
        runner = self._runner
        if runner is None:
            return self._tel.snapshot(self.clock.now(), self._extra())
        with runner.lock:
            return self._tel.snapshot(self.clock.now(), self._extra())

    def wait_for(self, predicate: Callable[[BaseState], bool], timeout: float) -> BaseState | None:
        """The first state satisfying `predicate` within `timeout` clock s, or None."""
        self._check_failed()
        ok = self._runner.wait(lambda: predicate(self._tel.snapshot(self.clock.now(), self._extra())), timeout)
        return self.state() if ok else None

    @property
    def info(self) -> DeviceInfo:
        st, s = self.session.status, self.session
        return DeviceInfo(kind="mavlink-pwm", model=f"MAV_TYPE {st.mav_type} / MAV_AUTOPILOT {st.autopilot}",
                          firmware=f"MAVLink {s.wire}", port=self._port.url if self._port else self.config.port,
                          details={"system": s.target, "component": self.config.target_component,
                                   "mixing": self.config.mixing, "method": self.config.method,
                                   "signed": s.codec.signing})

    @property
    def limits(self) -> DriveLimits:
        cfg = self.config
        return DriveLimits(max_v=cfg.max_v, max_w=cfg.max_w, wheel_base=cfg.wheel_base)

    # ---- mixing ----------------------------------------------------------------
    def _mix(self, v: float, w: float) -> dict[int, int]:
        cfg = self.config
        if cfg.mixing == "host":
            lu, ru = mixer.mix(v, w, cfg.wheel_base, cfg.left, cfg.right)
            return {cfg.left.channel: lu, cfg.right.channel: ru}
        if self._board_mixer is not None:  # what the board honours: its dead zone, whole percents, speed scale
            tu, su = self._board_mixer.channels(v, w)
        else:
            tu, su = mixer.board_channels(v, w, cfg.throttle, cfg.steering)
        return {cfg.throttle.channel: tu, cfg.steering.channel: su}

    def _extra(self) -> dict[str, Any]:
        s = self.session
        c = s.codec
        return {"lost": s.lost, "bad_frames": c.bad_frames, "garbage_bytes": c.garbage_bytes,
                "rejected_frames": c.rejected, "foreign_messages": sum(s.foreign.values()),
                "pulses": dict(s.pulses), "system": s.target}
