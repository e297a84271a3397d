"""One exception root for the project; leaves also inherit the builtin they resemble.

So a caller can catch `RobotError` for "anything this project raised", or the
builtin (`TimeoutError`, `OSError`, `ValueError`) where that is what it means.
"""

from __future__ import annotations

import enum


class RobotError(Exception):
    """Root of every error this project raises on purpose."""


class ConfigError(RobotError, ValueError):
    """A config or world file (or a --set override) is wrong.

    `problems` holds one line per bad key, each `path.to.key: what was wrong,
    what was expected`, so every mistake in a file is reported at once.
    """

    def __init__(self, problems: list[str] | str, source: str | None = None) -> None:
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        if len(self.problems) == 1:
            msg = head + self.problems[0]
        else:
            msg = head + f"{len(self.problems)} problems\n" + "\n".join("  " + p for p in self.problems)
        super().__init__(msg)


class DeviceError(RobotError):
    """A device misbehaved or could not be reached; the message names the device."""


class PortError(DeviceError, OSError):
    """A byte stream could not be opened or died; the message names the port and the likely fix."""


class DeviceTimeout(DeviceError, TimeoutError):
    """A device did not answer (or stopped reporting) within its deadline."""


class DeviceFailed(DeviceError):
    """A device's runner (its I/O thread, its port or its session) failed; raised from the next call.

    `device` names the device, `cause` is the original exception (also `__cause__`),
    so a failure in a thread is never lost and never reported without its origin.
    Build one with `DeviceFailed.of()`: a dead port gives a `PortFailed`, which is
    also a `PortError`, so code that handles a pulled cable keeps working.
    """

    device: str = ""
    cause: BaseException | None = None
    where: str = ""

    @classmethod
    def of(cls, device: str, cause: BaseException, where: str = "runner") -> "DeviceFailed":
        kind = PortFailed if isinstance(cause, PortError) else DeviceFailed
        err = kind(f"{device}: {where} failed: {type(cause).__name__}: {cause}")
        err.device, err.cause, err.where = device, cause, where
        err.__cause__ = cause
        return err


class PortFailed(DeviceFailed, PortError):
    """A runner's port died (cable pulled, device reset, write timed out)."""


class DeviceClosed(DeviceError):
    """A device was used after `close()`."""


class ProtocolError(DeviceError, ValueError):
    """A device answered with something the protocol does not allow."""


class StopReason(enum.Enum):
    """Why the motors were stopped: a code to branch on, never a sentence to parse.

    The value is the summary's `exit_reason` word for the stops that end a
    run with a `SafetyStop`; `label` is the human-readable text recorded in
    the loop's `stop_reasons`.
    """

    CAMERA_STALE = "camera-stale"
    BASE_STALE = "base-stale"
    OVERRUN = "overrun"
    STALL = "stall"
    EXCEPTION = "exception"
    OBSERVER = "observer"
    NON_FINITE = "non-finite"
    INTERRUPT = "interrupted"
    SIGNAL = "signal"
    OTHER = "safety-stop"

    @property
    def label(self) -> str:
        return _LABELS[self]


_LABELS = {
    StopReason.CAMERA_STALE: "camera stale",
    StopReason.BASE_STALE: "base stale",
    StopReason.OVERRUN: "overrun",
    StopReason.STALL: "stall",
    StopReason.EXCEPTION: "exception",
    StopReason.OBSERVER: "observer raised",
    StopReason.NON_FINITE: "non-finite command",
    StopReason.INTERRUPT: "interrupted",
    StopReason.SIGNAL: "signal",
    StopReason.OTHER: "safety stop",
}


class SafetyStop(RobotError):
    """The loop stopped the motors on purpose (stale camera, silent base, overrun policy).

    `reason` says why as a `StopReason`; the message is for people.
    """

    def __init__(self, message: str, reason: StopReason = StopReason.OTHER) -> None:
        super().__init__(message)
        self.reason = reason
