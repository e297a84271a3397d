"""The behaviour's output, and the interface every behaviour implements."""

from __future__ import annotations

import abc
from dataclasses import dataclass

from core.types import BaseState, PanTiltState
from vision.types import Percept


@dataclass(frozen=True)
class Command:
    """What the robot should do this tick: body velocity, optional head motion, optional phrase.

    `pan`/`tilt` (rad) are absolute head targets and `pan_rate`/`tilt_rate`
    (rad/s) rate commands; None leaves the head alone. `reason` says why,
    for logs and the status line.
    """

    v: float = 0.0
    w: float = 0.0
    pan: float | None = None
    tilt: float | None = None
    pan_rate: float | None = None
    tilt_rate: float | None = None
    say: str | None = None
    reason: str = ""


STOP = Command(0.0, 0.0, reason="stop")


class Behaviour(abc.ABC):
    """A behaviour is stepped once per tick; it must not block or do I/O."""

    @abc.abstractmethod
    def step(self, percept: Percept | None, state: BaseState, now: float,
             head: PanTiltState | None = None) -> Command:
        """One tick: the newest percept (None before the first frame), base state, time, and the head's position if any."""

    @property
    @abc.abstractmethod
    def state_name(self) -> str:
        """The current state, for the status line and the summary."""
