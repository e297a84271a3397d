"""The device interfaces every driver and every fake implements.

Lifecycle (gpiozero/py_trees style): a constructor does no I/O, `open()`
connects, `close()` is idempotent and leaves motors stopped, and use after
close raises `DeviceClosed` naming the device. Every device is a context
manager.

Two ways to run a device's I/O (docs/design.md, "Time and I/O"): on a robot
each driver runs its own reader thread; in lockstep simulation the runner
calls `poll(now)` once per simulated step and the driver drains its port
without blocking. A driver that supports lockstep implements `Pollable`.

`DriveBase.drive()` and `PanTilt.move_to()/move_rate()` are template methods
(as python-can's `BusABC.recv()` wraps `_recv_internal()`): the base class
does once what every driver must do (closed check, a failed runner re-raised,
non-finite values turned into a stop, clipping to the limits) and then calls
the driver's `_drive()` / `_move_to()` / `_move_rate()`, so no driver can
forget a guard (a NaN once became full speed on a PWM base).
"""

from __future__ import annotations

import abc
import logging
import math
from typing import Any, Callable, Protocol, runtime_checkable

from drivers import safety_net
from core.errors import DeviceClosed
from core.types import BaseState, DeviceInfo, DriveLimits, Frame, Intrinsics, PanTiltLimits, PanTiltState

log = logging.getLogger(__name__)


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(float(x), lo), hi)


@runtime_checkable
class Pollable(Protocol):
    """A device or fake whose I/O is serviced by the simulation runner, one call per step."""

    def poll(self, now: float) -> None: ...


class Device(abc.ABC):
    """Shared lifecycle: cheap constructor, explicit open, idempotent close."""

    name: str = "device"

    def __init__(self, name: str | None = None) -> None:
        if name is not None:
            self.name = name
        self._opened = False
        self._closed = False
        self._nonfinite_logged = False

    def open(self) -> None:
        """Connect to the device. Idempotent."""
        self._check_not_closed()
        if not self._opened:
            self._open()
            self._opened = True
            safety_net.watch(self)  # stopped and closed at exit, SIGTERM or an uncaught exception

    def close(self) -> None:
        """Stop anything moving and release the device. Idempotent; never raises for a dead device."""
        if self._closed:
            return
        self._closed = True
        if self._opened:
            self._close()

    @property
    def closed(self) -> bool:
        return self._closed

    def _check_not_closed(self) -> None:
        if self._closed:
            raise DeviceClosed(f"{self.name}: used after close()")

    def _check_failed(self) -> None:
        """Re-raise a failure recorded by the device's runner or reader thread (default: nothing to check).

        Drivers with a `drivers.runner.Runner` override this with `runner.check()`,
        which raises `DeviceFailed` naming the device.
        """

    def _nonfinite(self, call: str, values: tuple[float | None, ...]) -> None:
        """A NaN/inf command: stop instead, and say so once per device (a loop would repeat it every tick)."""
        if not self._nonfinite_logged:
            self._nonfinite_logged = True
            log.warning("%s: %s%s is not finite; stopping instead (logged once)", self.name, call, values)
        self.stop()

    def _open(self) -> None:  # pragma: no cover - trivial default
        pass

    def _close(self) -> None:  # pragma: no cover - trivial default
        pass

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class DriveBase(Device):
    """A mobile base commanded by body velocity (unicycle model)."""

    name = "base"

    def drive(self, v: float, w: float) -> None:
        """Command forward speed `v` (m/s) and turn rate `w` (rad/s, CCW positive).

        Values beyond `limits` are clipped, not refused: a behaviour asking
        too much still gets the closest safe motion. A NaN or infinite value
        stops the base (logged once): nobody decided that motion.
        """
        self._check_not_closed()
        self._check_failed()
        if not (math.isfinite(v) and math.isfinite(w)):
            self._nonfinite("drive", (v, w))
            return
        lim = self.limits
        self._drive(_clip(v, -lim.max_v, lim.max_v), _clip(w, -lim.max_w, lim.max_w))

    @abc.abstractmethod
    def _drive(self, v: float, w: float) -> None:
        """Send a command already checked finite and clipped to `limits`."""

    @abc.abstractmethod
    def stop(self) -> None:
        """Command zero velocity now. Must be safe to call at any time, even half-open."""

    def state(self) -> BaseState:
        """The newest state the device reported (never blocks); closed or a failed runner raises first."""
        self._check_not_closed()
        self._check_failed()
        return self._state_now()

    @abc.abstractmethod
    def _state_now(self) -> BaseState:
        """The driver's newest state, without the failure check `state()` makes."""

    @property
    @abc.abstractmethod
    def info(self) -> DeviceInfo: ...

    @property
    @abc.abstractmethod
    def limits(self) -> DriveLimits: ...

    def _close(self) -> None:
        try:
            self.stop()
        finally:
            self._release()

    def _release(self) -> None:
        """Free the transport after the stop was sent."""

    def _stop_on_failure(self, runner: Any, stop_bytes: Callable[[], bytes]) -> None:
        """Have `runner` write this base's stop straight onto its port the moment its thread fails.

        Why: a dead reader or writer leaves the wheels on their last command until the
        firmware's own watchdog; the next drive()/state()/stop() may be a tick away or
        never come. Shared by every runner-based driver (P2OS, Kobuki, MAVLink PWM).
        """

        def hook(exc: BaseException) -> None:
            if runner.write_direct(stop_bytes()):
                log.warning("%s: stop written straight to the port after the failure (%r)", self.name, exc)

        runner.on_failure = hook


class PanTilt(Device):
    """A pan-tilt(-zoom) camera head. Angles in radians, rates in rad/s."""

    name = "pantilt"

    def move_to(self, pan: float, tilt: float, speed: float | None = None) -> None:
        """Absolute move; `speed` as a fraction 0..1 of the head's top speed (None: top speed).

        Angles beyond `limits` are clipped; a non-finite value stops the head (logged once).
        """
        self._check_not_closed()
        self._check_failed()
        if not (math.isfinite(pan) and math.isfinite(tilt) and (speed is None or math.isfinite(speed))):
            self._nonfinite("move_to", (pan, tilt, speed))
            return
        lim = self.limits
        cp, ct = _clip(pan, lim.pan_min, lim.pan_max), _clip(tilt, lim.tilt_min, lim.tilt_max)
        if (cp, ct) != (pan, tilt):
            self._warn_clipped(pan, tilt)
        self._move_to(cp, ct, None if speed is None else _clip(speed, 0.0, 1.0))

    def _warn_clipped(self, pan: float, tilt: float) -> None:
        """An absolute target outside the mechanical range is a config or geometry mistake worth a line."""
        lim = self.limits
        log.warning("%s: pan %.3f / tilt %.3f rad is outside the range (pan %.3f..%.3f, tilt %.3f..%.3f); clipped",
                    self.name, pan, tilt, lim.pan_min, lim.pan_max, lim.tilt_min, lim.tilt_max)

    def move_rate(self, pan_rate: float, tilt_rate: float) -> None:
        """Drive at a rate until told otherwise (0, 0 stops); rates beyond `limits` are clipped."""
        self._check_not_closed()
        self._check_failed()
        if not (math.isfinite(pan_rate) and math.isfinite(tilt_rate)):
            self._nonfinite("move_rate", (pan_rate, tilt_rate))
            return
        lim = self.limits
        self._move_rate(_clip(pan_rate, -lim.max_pan_rate, lim.max_pan_rate),
                        _clip(tilt_rate, -lim.max_tilt_rate, lim.max_tilt_rate))

    @abc.abstractmethod
    def _move_to(self, pan: float, tilt: float, speed: float | None) -> None:
        """Absolute move already checked finite and clipped to `limits` (speed in 0..1 or None)."""

    @abc.abstractmethod
    def _move_rate(self, pan_rate: float, tilt_rate: float) -> None:
        """Rate move already checked finite and clipped to `limits`."""

    @abc.abstractmethod
    def stop(self) -> None: ...

    def move_by(self, dpan: float, dtilt: float, speed: float | None = None) -> None:
        """Relative move from the current position."""
        st = self.position()
        self.move_to(st.pan + dpan, st.tilt + dtilt, speed)

    def home(self) -> None:
        self.move_to(0.0, 0.0)

    def position(self) -> PanTiltState:
        """Newest known position (never blocks on the wire); closed or a failed runner raises first."""
        self._check_not_closed()
        self._check_failed()
        return self._position_now()

    def _position_now(self) -> PanTiltState:
        """The driver's newest position, without the checks `position()` makes (or override `position`)."""
        raise NotImplementedError(f"{type(self).__name__} implements neither position() nor _position_now()")

    def zoom_to(self, fraction: float) -> None:
        """Zoom 0 (wide) .. 1 (tele); heads without zoom ignore it."""

    @property
    @abc.abstractmethod
    def limits(self) -> PanTiltLimits: ...

    @property
    @abc.abstractmethod
    def info(self) -> DeviceInfo: ...

    def _close(self) -> None:
        try:
            self.stop()
        finally:
            self._release()

    def _release(self) -> None:
        """Free the transport after the stop was sent."""


class FrameSource(Device):
    """A camera: hands over its newest frame; capture runs on its own."""

    name = "camera"

    @abc.abstractmethod
    def latest(self) -> Frame | None:
        """The newest frame captured so far (None before the first). Never blocks, never queues."""

    @property
    @abc.abstractmethod
    def intrinsics(self) -> Intrinsics: ...

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="camera", model=type(self).__name__)

    @property
    def has_depth(self) -> bool:
        return False


class Speaker(Device):
    """Something that can say a phrase or play a sound (Kobuki tones, P2OS beeps, espeak-ng)."""

    name = "speaker"

    @abc.abstractmethod
    def say(self, phrase: str) -> None:
        """Speak or signal `phrase`; devices without speech map it to a sound. Never blocks the loop."""

    def play(self, sound: str) -> None:
        """Play a named sound where the device has them; default: say its name."""
        self.say(sound)
