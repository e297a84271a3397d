"""The control loop: one fixed-rate tick reading the newest frame and base state, deciding, commanding.

Safety is the loop's first job: no command goes to the motors unless every
input it was computed from is fresh at the moment it is sent.

- Stop is sent first on any exception in the tick or in one of its
  observers, on a stale camera (no new frame for `camera_timeout`), on a
  base that stops reporting (`base_timeout`, checked immediately before the
  command is sent, against a state read after perception), and, on a real
  robot, by a watchdog thread when a tick stalls.
- Every emergency stop sets a halted latch: until a camera frame AND a base
  report newer than the stop arrive, ticks send stop and nothing else, so a
  tick that was stuck while the watchdog stopped the base cannot undo the
  stop with a command computed before it.
- Overrun policy: a tick whose inputs are older than one period by the time
  its command would go out does not send it; it sends stop instead. After
  `overrun_limit` overrunning ticks in a row the loop stops the robot for
  good (`SafetyStop`, reason `OVERRUN`).
- Reported once: the loop is the one place that decides a camera or base has
  gone stale. The first stale tick stops and raises `SafetyStop` naming the
  device; later ticks while it stays stale stop and hold quietly (`held`,
  no second raise), and its coming back is logged once at INFO. (The drivers
  log their own side of a silent link at INFO, so one pulled cable is one
  report.) A late tick is logged once per run of late ticks, unless the
  stall watchdog already reported (and stopped) that stall. A device that
  fails (`DeviceError`) is the same: the first failing tick stops and
  re-raises; later ticks that fail with the same error (class and text
  without its numbers) before any tick has run through again stop, latch
  halted and hold quietly (`held`, reason EXCEPTION), and the first tick
  that runs through again is logged once at INFO. A different error, or the
  same one after a tick ran through, is a new fault and is raised.
- The startup grace covers only a base that has not reported yet: once it has,
  a silence is judged against `base_timeout` from the first tick.

Time: `now` (the tick's time) and `clock` (the robot's clock, read again
before sending) are the same time line; a bare `Loop` without a clock
measures its own elapsed time with `perf_counter`. The loop holds no
globals and never sleeps itself: the runner (real time or lockstep
simulation) decides when `tick()` is called.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

from behaviours.types import Behaviour, Command, STOP
from core.errors import DeviceError, SafetyStop, StopReason
from drivers.interfaces import DriveBase, FrameSource, PanTilt, Speaker
from core.types import BaseState, Frame
from vision.types import Percept

log = logging.getLogger(__name__)


class Perception(Protocol):
    def process(self, image, timestamp: float, pan: float = 0.0, tilt: float = 0.0,
                camera_moving: bool = False, depth=None, seq: int = -1) -> Percept: ...


class NonFiniteCommand(ValueError):
    """The behaviour returned NaN or infinity: the loop stops and raises this rather than send it."""


@dataclass
class TickRecord:
    """What one tick saw and did, for telemetry and the summary.

    `command` is what the behaviour decided; `held` says why it was not sent
    (stop went out instead), None when it was sent.
    """

    now: float
    state_name: str
    percept: Percept | None
    base: BaseState
    command: Command
    compute_s: float
    overrun: bool
    frame: Frame | None = None
    held: StopReason | None = None


@dataclass
class LoopLimits:
    period: float
    camera_timeout: float
    base_timeout: float
    startup_grace: float
    overrun_limit: int = 3


@dataclass
class LoopStats:
    ticks: int = 0
    overruns: int = 0
    consecutive_overruns: int = 0
    frames_processed: int = 0
    worst_compute_s: float = 0.0
    compute_total_s: float = 0.0
    stop_reasons: list[str] = field(default_factory=list)
    stop_times: list[float] = field(default_factory=list)
    stop_codes: list[StopReason] = field(default_factory=list)
    withheld: int = 0  # ticks whose command was not sent (halted, or inputs older than a period)


def _error_kind(exc: BaseException) -> tuple[type, str]:
    """What makes two device errors the same fault: the class and the text without its numbers."""
    return type(exc), "".join(c for c in str(exc) if not (c.isdigit() or c == "."))


def _exception_code(exc: BaseException) -> StopReason:
    if isinstance(exc, NonFiniteCommand):
        return StopReason.NON_FINITE
    if isinstance(exc, KeyboardInterrupt):
        return StopReason.INTERRUPT
    return StopReason.EXCEPTION


class Loop:
    """One robot's tick. Built from already-open devices; owns none of them."""

    def __init__(self, camera: FrameSource, base: DriveBase, perception: Perception, behaviour: Behaviour,
                 limits: LoopLimits, pantilt: PanTilt | None = None,
                 observers: list[Callable[[TickRecord], None]] | None = None,
                 perf_counter: Callable[[], float] = time.perf_counter, speaker: Speaker | None = None,
                 clock: Callable[[], float] | None = None) -> None:
        self.camera = camera
        self.speaker = speaker
        self.base = base
        self.pantilt = pantilt
        self.perception = perception
        self.behaviour = behaviour
        self.limits = limits
        self.observers = list(observers or [])
        self.stats = LoopStats()
        self._perf = perf_counter
        self._clock = clock
        self._start: float | None = None
        self._last_seq = -1
        self._last_percept: Percept | None = None
        self._last_frame_time: float | None = None
        self._now = 0.0
        self._t0 = self._perf()
        self.last_tick_wall = self._perf()
        # the halted latch: set by every emergency stop (from any thread), cleared by fresh inputs
        self._latch = threading.Lock()
        self._halt_time: float | None = None
        self._halt_seq = -1
        self._halt_gen = 0
        # inputs reported stale and not yet back, with when they were reported (the one report per outage)
        self._stale: dict[StopReason, float] = {}
        self._base_seen = False  # a fresh base report has been seen: the startup grace no longer applies
        self._late_reported = False  # this run of late ticks has been reported (by the watchdog or a log line)
        # the device error that halted the loop and is still failing, with when it was reported (one report)
        self._failing: tuple[tuple[type, str], float] | None = None
        self._last_state: BaseState | None = None  # the newest base report a tick read, for held records

    def time(self) -> float:
        """The robot's time now: the injected clock, or the tick's time plus what the loop itself has used since."""
        if self._clock is not None:
            return self._clock()
        return self._now + (self._perf() - self._t0)

    @property
    def halted(self) -> bool:
        """True while the latch holds: only stop is sent until fresh inputs arrive."""
        return self._halt_time is not None

    def emergency_stop(self, reason: StopReason | str, detail: str = "", now: float | None = None) -> None:
        """Latch halted, then stop the base (and head) before anything else; never raises. Safe from any thread."""
        if isinstance(reason, str):  # a caller's own words: kept as the text, coded OTHER
            reason, detail = StopReason.OTHER, detail or reason
        self._set_latch()
        if reason is StopReason.STALL:
            self._late_reported = True  # the watchdog said it: the late tick that follows need not say it again
        self.stats.stop_codes.append(reason)
        self.stats.stop_reasons.append(f"{reason.label}: {detail}" if detail else reason.label)
        self.stats.stop_times.append(self._now if now is None else now)
        for dev in (self.base, self.pantilt):
            if dev is None:
                continue
            try:
                dev.stop()
            except Exception as exc:  # the device may be the thing that died
                log.error("%s: stop failed during emergency stop (%s)", dev.name, exc)

    def _set_latch(self) -> None:
        t_halt = self.time()
        with self._latch:
            self._halt_time = t_halt if self._halt_time is None else max(self._halt_time, t_halt)
            self._halt_seq = self._last_seq
            self._halt_gen += 1

    def _release_if_fresh(self, frame: Frame | None, state: BaseState) -> bool:
        """Clear the latch when both a new frame and a base report are newer than the stop; True while still halted."""
        with self._latch:
            halt = self._halt_time
            if halt is None:
                return False
            fresh = (frame is not None and frame.seq != self._halt_seq and frame.timestamp > halt
                     and state.timestamp > halt)
            if fresh:
                self._halt_time = None
                log.info("loop: fresh frame and base report after the stop at %.3f s: moving again", halt)
            return not fresh

    def tick(self, now: float) -> TickRecord:
        """Run one tick at time `now`. Raises SafetyStop (after stopping) on stale inputs; stops and re-raises on errors.

        Observers run inside the guard: one that raises stops the robot
        (reason OBSERVER) before its error propagates.
        """
        t0 = self._perf()
        self._t0 = t0
        self._now = now
        if self._start is None:
            self._start = now
        failing = False
        try:
            record = self._tick(now, t0)
        except SafetyStop:
            raise  # already stopped, with its own reason
        except DeviceError as exc:
            if self._failing is not None and self._failing[0] == _error_kind(exc):
                record = self._hold_failing(now, t0, exc)  # reported when it started: stop and hold, quietly
                failing = True
            else:
                self._failing = (_error_kind(exc), now)
                self.emergency_stop(StopReason.EXCEPTION, f"{type(exc).__name__}: {exc}")
                raise
        except BaseException as exc:
            self.emergency_stop(_exception_code(exc), f"{type(exc).__name__}: {exc}")
            raise
        finally:
            # every tick that ends is a tick, also one that stopped on a stale input: the stall
            # watchdog must not take a run of stale-input stops for a stuck loop
            self.last_tick_wall = self._perf()
        if not failing and self._failing is not None:
            log.info("loop: a tick ran through again %.2f s after %s", now - self._failing[1],
                     self._failing[0][0].__name__)
            self._failing = None
        for obs in self.observers:
            try:
                obs(record)
            except BaseException as exc:
                self.emergency_stop(StopReason.OBSERVER, f"{type(exc).__name__}: {exc}")
                raise
        return record

    def _tick(self, now: float, t0: float) -> TickRecord:
        lim = self.limits
        frame = self.camera.latest()
        if frame is not None and frame.seq != self._last_seq:
            # staleness runs from the frame's own capture time (the loop's clock), not from the tick that
            # first saw it: a frame caught late in a tick period would otherwise buy up to a tick more
            stamp = frame.timestamp
            self._last_frame_time = min(now, stamp) if math.isfinite(stamp) else now
        since = now - (self._last_frame_time if self._last_frame_time is not None else self._start)
        allowed = lim.camera_timeout if self._last_frame_time is not None else max(lim.camera_timeout, lim.startup_grace)
        if since > allowed:
            if StopReason.CAMERA_STALE in self._stale:  # reported when it went stale: stop and hold, quietly
                return self._hold_stale(now, t0, frame, StopReason.CAMERA_STALE)
            self._stale[StopReason.CAMERA_STALE] = now
            self.emergency_stop(StopReason.CAMERA_STALE)
            raise SafetyStop(f"{self.camera.name}: no new frame for {since:.2f} s (limit {allowed:.2f} s); "
                             "motors stopped. Check the camera cable and that nothing else uses the camera.",
                             StopReason.CAMERA_STALE)
        self._back(StopReason.CAMERA_STALE, self.camera.name, "new frames again", now)
        percept = self._last_percept
        if frame is not None and frame.seq != self._last_seq:
            self._last_seq = frame.seq
            percept = self.perception.process(frame.image, frame.timestamp, frame.pan, frame.tilt,
                                              frame.camera_moving, frame.depth, frame.seq)
            if (percept.pan, percept.tilt) != (frame.pan, frame.tilt):
                percept = dataclasses.replace(percept, pan=frame.pan, tilt=frame.tilt)
            self._last_percept = percept
            self.stats.frames_processed += 1
        state = self.base.state()  # after perception: the newest report, not one from before a slow frame
        self._last_state = state
        head = self.pantilt.position() if self.pantilt is not None else None
        command = self.behaviour.step(percept, state, now, head)
        declined = getattr(self.behaviour, "declined_tracks", None)
        decline = getattr(self.perception, "decline", None)
        if declined is not None and decline is not None:  # look-alikes the behaviour turned down: for the next frame
            decline(declined)
        if not (math.isfinite(command.v) and math.isfinite(command.w)):
            raise NonFiniteCommand(f"behaviour returned a non-finite command {command}")
        held, late = self._send(now, frame, state, command)
        compute = self._perf() - t0
        self.last_tick_wall = self._perf()
        st = self.stats
        st.ticks += 1
        st.compute_total_s += compute
        st.worst_compute_s = max(st.worst_compute_s, compute)
        overrun = late or self.time() - now > lim.period
        if overrun:
            st.overruns += 1
            st.consecutive_overruns += 1
            if not self._late_reported:
                self._late_reported = True
                log.warning("loop: tick overran: %.2f s for a %.1f ms period; %s", self.time() - now,
                            lim.period * 1000, "its command was held, stop sent" if held else "late")
            if lim.overrun_limit and st.consecutive_overruns >= lim.overrun_limit:
                self.emergency_stop(StopReason.OVERRUN)
                raise SafetyStop(f"loop: {st.consecutive_overruns} ticks in a row took longer than the "
                                 f"{lim.period * 1000:.1f} ms period; motors stopped. Lower loop.rate or the "
                                 "camera resolution.", StopReason.OVERRUN)
        else:
            st.consecutive_overruns = 0
            self._late_reported = False
        return TickRecord(now, self.behaviour.state_name, percept, state, command, compute, overrun, frame, held)

    def _back(self, reason: StopReason, name: str, what: str, now: float) -> None:
        """An input reported stale is fresh again: say so once (INFO; the latch still needs fresh inputs)."""
        since = self._stale.pop(reason, None)
        if since is not None:
            log.info("%s: %s after %.2f s", name, what, now - since)

    def _stop_all(self) -> None:
        self.base.stop()
        if self.pantilt is not None:
            self.pantilt.stop()

    def _hold_stale(self, now: float, t0: float, frame: Frame | None, reason: StopReason) -> TickRecord:
        """A tick while an input already reported stale stays stale: stop, decide nothing, raise nothing."""
        self._stop_all()
        return self._held_record(now, t0, self.base.state(), frame, reason)

    def _held_record(self, now: float, t0: float, state: BaseState, frame: Frame | None,
                     reason: StopReason) -> TickRecord:
        """Count a tick that sent stop instead of deciding, and say so in its record."""
        st = self.stats
        st.ticks += 1
        st.withheld += 1
        compute = self._perf() - t0
        st.compute_total_s += compute
        st.worst_compute_s = max(st.worst_compute_s, compute)
        return TickRecord(now, self.behaviour.state_name, self._last_percept, state, STOP, compute, False, frame,
                          reason)

    def _hold_failing(self, now: float, t0: float, exc: DeviceError) -> TickRecord:
        """A tick that failed as the one that halted the loop: stop again, report nothing new."""
        log.debug("loop: still failing: %s", exc)
        self._set_latch()  # as after the first report: only fresh inputs after it may move the robot again
        for dev in (self.base, self.pantilt):
            if dev is not None:
                try:
                    dev.stop()
                except Exception as stop_exc:  # the failing device may be this one
                    log.debug("%s: stop failed while held (%s)", dev.name, stop_exc)
        state = self._last_state if self._last_state is not None else BaseState(timestamp=self._start or now)
        return self._held_record(now, t0, state, None, StopReason.EXCEPTION)

    def _send(self, now: float, frame: Frame | None, state: BaseState,
              command: Command) -> tuple[StopReason | None, bool]:
        """Send the command if every input is still fresh now; else stop.

        Returns why it was held (None: sent) and whether the tick was late
        (its inputs older than a period when the command was due to go out).
        """
        lim = self.limits
        t_send = self.time()
        base_age = t_send - state.timestamp
        grace = lim.startup_grace if not self._base_seen and now - self._start < lim.startup_grace else 0.0
        if base_age > max(lim.base_timeout, grace):
            if StopReason.BASE_STALE in self._stale:  # reported when it went silent: stop and hold, quietly
                self.stats.withheld += 1
                self._stop_all()
                return StopReason.BASE_STALE, t_send - now > lim.period
            self._stale[StopReason.BASE_STALE] = now
            self.emergency_stop(StopReason.BASE_STALE)
            raise SafetyStop(f"{self.base.name}: no report for {base_age:.2f} s (limit {lim.base_timeout:.2f} s); "
                             "motors stopped. Check the base's cable and power.", StopReason.BASE_STALE)
        if base_age <= lim.base_timeout:
            self._base_seen = True
            self._back(StopReason.BASE_STALE, self.base.name, "reporting again", now)
        gen = self._halt_gen
        held: StopReason | None = None
        if self._release_if_fresh(frame, state):
            held = self.stats.stop_codes[-1] if self.stats.stop_codes else StopReason.OTHER  # still halted by it
        late = t_send - now > lim.period
        if held is None and late:
            held = StopReason.OVERRUN  # computed from inputs older than a period: not sent
        if held is not None:
            self.stats.withheld += 1
            self.base.stop()
            return held, late
        self.base.drive(command.v, command.w)
        if self.pantilt is not None:
            if command.pan is not None or command.tilt is not None:
                cur = self.pantilt.position()
                self.pantilt.move_to(cur.pan if command.pan is None else command.pan,
                                     cur.tilt if command.tilt is None else command.tilt)
            elif command.pan_rate is not None or command.tilt_rate is not None:
                self.pantilt.move_rate(command.pan_rate or 0.0, command.tilt_rate or 0.0)
        if self._halt_gen != gen:  # halted (by the watchdog) while the command went out: it must not stand
            self.base.stop()
            if self.pantilt is not None:
                self.pantilt.stop()
            self.stats.withheld += 1
            return StopReason.STALL, late
        if command.say and self.speaker is not None:
            try:
                self.speaker.say(command.say)
            except Exception as exc:  # a failed phrase must never stop the robot
                log.warning("%s: could not say %r (%s)", self.speaker.name, command.say, exc)
        return None, late


class StallWatchdog:
    """On a real robot: stop the base from another thread when the loop has not ticked for `timeout` s.

    A tick stuck in perception or a blocked driver call must not leave the
    motors running on the last command.
    """

    def __init__(self, loop: Loop, timeout: float, perf_counter: Callable[[], float] = time.perf_counter) -> None:
        self.loop = loop
        self.timeout = timeout
        self._perf = perf_counter
        self._stop = threading.Event()
        self.fired = 0
        self._thread = threading.Thread(target=self._run, name="loop-watchdog", daemon=True)

    def start(self) -> "StallWatchdog":
        self._thread.start()
        return self

    def _run(self) -> None:
        armed = True
        while not self._stop.wait(self.timeout / 4):
            late = self._perf() - self.loop.last_tick_wall
            if late > self.timeout and armed:
                log.error("loop stalled for %.2f s: stopping the base", late)
                self.fired += 1
                self.loop.emergency_stop(StopReason.STALL, f"no tick for {late:.2f} s")
                armed = False
            elif late <= self.timeout:
                armed = True

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)


__all__ = ["Loop", "LoopLimits", "LoopStats", "NonFiniteCommand", "StallWatchdog", "TickRecord", "STOP"]
