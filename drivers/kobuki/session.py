"""Sans-I/O Kobuki host core: feedback bytes and the time in, events and base-control bytes out.

It owns the protocol's timing rules (sheet §3, §7.3, §8 "What a driver must
do") so the driver only converts units and keeps state:

- say nothing until the base has spoken (as kobuki_core: no byte goes out
  before the first valid feedback packet);
- ask for the identity (hardware/firmware version, unique id; controller
  gains) while `identity_until` lasts, and again after a link loss, because
  the base that comes back may be another one;
- keep-alive: resend the current base-control command every
  `refresh_interval`, well inside the firmware's own command timeout;
- watchdogs: no valid packet for `feedback_timeout` -> the link is lost,
  stop; no command for `command_timeout` while moving -> stop; and while
  the link is lost every command becomes a stop (never move blind).

It never reads, writes or sleeps, and takes no lock: `feed(data, now) ->
events`, `poll(now) -> bytes`, `next_deadline` and the command methods
(each returns the bytes to write) are the whole interface; whoever runs it
serialises the calls.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from drivers.kobuki import codec
from drivers.line_noise import NoiseReport
from drivers.kobuki.feedback import Feedback, decode_feedback

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LinkLost:
    """No valid feedback for `silent` s: the session has commanded a stop."""

    timestamp: float
    silent: float


@dataclass(frozen=True)
class LinkBack:
    """Valid feedback again after a loss (`gap` s since the last packet before it)."""

    timestamp: float
    gap: float


@dataclass(frozen=True)
class Resync:
    """The parser skipped `dropped` bytes of garbage or bad packets to find the next header."""

    timestamp: float
    dropped: int


@dataclass(frozen=True)
class CommandTimeout:
    """No command for `idle` s while the wheels were commanded to move: the session sent a stop."""

    timestamp: float
    idle: float


class KobukiSession:
    """The host side of one Kobuki serial link."""

    def __init__(self, feedback_timeout: float = 0.2, command_timeout: float = 0.6,
                 refresh_interval: float = 0.1, identity_timeout: float = 1.0, name: str = "kobuki") -> None:
        self.feedback_timeout = feedback_timeout
        self.command_timeout = command_timeout
        self.refresh_interval = refresh_interval
        self.identity_timeout = identity_timeout
        self.name = name
        self.noise = NoiseReport(name, log, what="bytes of garbage or bad packets (resync)")
        self._parser = codec.PacketParser()
        self._out = bytearray()
        self._now = -math.inf
        self.packets = 0          # feedback packets with core sensor data
        self.bytes_seen = 0
        self.alive = False
        self.last_packet: float | None = None
        self.command = (0, 0)     # speed mm/s, radius mm as last sent
        self.moving = False
        self.last_command = -math.inf
        self.last_write = -math.inf
        self.identity_until = -math.inf
        self.identified = False   # unique id heard
        self.have_gains = False
        self.reask = False        # ask for the identity again when the stream comes (back)
        self.events: list[object] = []  # watchdog events of poll(), handed over by the next feed()

    # ---- bytes in ---------------------------------------------------------------------
    def feed(self, data: bytes, now: float) -> list[object]:
        """Parse `data`; returns the watchdog events of earlier polls, then each decoded `Feedback`
        and link event, in order."""
        self._now = max(self._now, now)
        events, self.events = self.events, []
        if not data:
            return events
        self.bytes_seen += len(data)
        before = self._parser.dropped_bytes
        payloads = self._parser.feed(data)
        dropped = self._parser.dropped_bytes - before
        if dropped:
            events.append(Resync(now, dropped))
            self.noise.skipped(dropped, now)
        for payload in payloads:
            fb = decode_feedback(payload)
            self._on_feedback(fb, now, events)
            events.append(fb)
        return events

    def _on_feedback(self, fb: Feedback, now: float, events: list[object]) -> None:
        if fb.unique_id is not None:
            self.identified = True
            self.reask = False
        if fb.controller is not None:
            self.have_gains = True
        if fb.core is None:
            return
        self.packets += 1
        if not self.alive:
            if self.last_packet is not None:
                events.append(LinkBack(now, now - self.last_packet))
                log.info("%s: feedback resumed after %.2f s", self.name, now - self.last_packet)  # INFO: the loop reports a silent base once (SafetyStop naming it), docs/readme/reliability.md
            if self.reask:
                self.identity_until = now + self.identity_timeout
            self.alive = True
        self.last_packet = now
        if (not self.identified or self.reask) and now <= self.identity_until:
            self._queue_identity()

    # ---- bytes out --------------------------------------------------------------------
    def poll(self, now: float) -> bytes:
        """The link-loss and command watchdogs, the keep-alive refresh, then whatever is queued."""
        self._now = max(self._now, now)
        self.noise.poll(now)
        self._service(now)
        return self.take()

    def _service(self, now: float) -> None:
        if self.packets == 0:  # like kobuki_core: say nothing until the base has spoken
            return
        if self.alive and self.last_packet is not None and now - self.last_packet > self.feedback_timeout:
            self.alive = False
            self.reask = True  # re-ask versions when it comes back: it may be another base
            self.events.append(LinkLost(now, now - self.last_packet))
            log.info("%s: no valid feedback for %.2f s (stream frozen or cable loose); commanding stop",
                     self.name, now - self.last_packet)  # INFO: the loop reports a silent base once (SafetyStop naming it), docs/readme/reliability.md
            self._queue_command(0, 0, now)
            return
        if self.moving and now - self.last_command > self.command_timeout:
            self.events.append(CommandTimeout(now, now - self.last_command))
            log.info("%s: no drive() for %.2f s; commanding stop", self.name, now - self.last_command)
            self._queue_command(0, 0, now)
            return
        if now - self.last_write >= self.refresh_interval:
            self._queue_command(*self.command, now=now)

    def take(self) -> bytes:
        """Hand over (and forget) every byte queued so far."""
        data = bytes(self._out)
        self._out.clear()
        return data

    @property
    def next_deadline(self) -> float | None:
        """When poll() must next run: at once with bytes queued, else the earliest watchdog or refresh."""
        if self._out:
            return self._now
        if self.packets == 0:
            return None
        times = [self.last_write + self.refresh_interval]
        if self.alive and self.last_packet is not None:
            times.append(self.last_packet + self.feedback_timeout)
        if self.moving:
            times.append(self.last_command + self.command_timeout)
        return min(times)

    # ---- commands (each returns the bytes to write now) --------------------------------
    def drive(self, speed: int, radius: int, now: float) -> bytes:
        """A base-control command from the host; a stop while the link is lost (never move blind)."""
        self._now = max(self._now, now)
        if not self.alive:
            speed, radius = 0, 0
        self.last_command = now
        return self._command_bytes(speed, radius, now)

    def stop(self, now: float) -> bytes:
        """Zero speed now; clears the moving flag so the command watchdog has nothing to do."""
        self._now = max(self._now, now)
        return self._command_bytes(0, 0, now)

    def request_identity(self, now: float) -> bytes:
        """Start asking for versions, unique id and gains (repeated on each packet until answered)."""
        self._now = max(self._now, now)
        self.identity_until = now + self.identity_timeout
        return self._identity_bytes()

    def restart(self, now: float) -> None:
        """A new port to the same (or another) base: forget partial packets, the command and the link."""
        self._parser.reset()
        self._out.clear()
        self.alive = False
        self.command, self.moving = (0, 0), False
        self.identity_until = now + self.identity_timeout
        self.reask = True

    # ---- internals ---------------------------------------------------------------------
    def _command_bytes(self, speed: int, radius: int, now: float) -> bytes:
        self.command = (speed, radius)
        self.moving = speed != 0
        self.last_write = now
        return codec.encode_base_control(speed, radius)

    def _queue_command(self, speed: int, radius: int, now: float) -> None:
        self._out += self._command_bytes(speed, radius, now)

    def _identity_bytes(self) -> bytes:
        data = codec.encode_request_extra(codec.EXTRA_IDENTITY)
        if not self.have_gains:
            data += codec.encode_get_controller_gain()
        return data

    def _queue_identity(self) -> None:
        self._out += self._identity_bytes()
