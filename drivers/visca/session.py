"""Sans-I/O VISCA controller core: requests in, bytes out; replies in, state out.

It owns the rules of sheet section 3 so the driver only does I/O and units:

- at most one message is "unanswered" at a time (a command waiting for its
  ACK, or an inquiry / device setting waiting for its answer), because the
  camera's ACKs and socket-0 answers carry nothing else to match them by;
- the two-socket buffer (3.2): a command is only sent while fewer than two
  are executing; a newer command of the same group (pan-tilt, zoom)
  replaces a queued one, and cancels the oldest executing one of its group
  when both sockets are taken;
- every error reply (3.1) becomes a retry (buffer full, not executable), a
  recorded error for the caller (syntax, length, a retry budget used up,
  no answer), or a log line (cancelled, no socket);
- VISCA over IP (11): the 8-byte header, sequence numbers that wrap, RESET,
  retransmission with the same number, and "sequence abnormal" handling.

It never reads, writes or sleeps: `feed(data, now)` and `service(now) ->
list[bytes]` are the whole interface.
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from core.errors import DeviceError, DeviceTimeout, ProtocolError
from drivers.visca import codec
from drivers.visca.codec import Reply

log = logging.getLogger(__name__)

RETRY_BACKOFF = 0.05  # s per retry after "buffer full" / "not executable"
SOCKETS = 2           # sheet 3.2

_PTYPE = {"command": codec.PT_COMMAND, "inquiry": codec.PT_INQUIRY, "setting": codec.PT_SETTING,
          "cancel": codec.PT_COMMAND, "control": codec.PT_CONTROL}


@dataclass(eq=False)
class Request:
    """One message to the camera and what became of it.

    kind: "command" (ACK then completion, takes a socket), "inquiry" or
    "setting" (one socket-0 answer), "broadcast" (comes back round the
    ring; serial only), "cancel", "control" (VISCA-over-IP RESET).
    """

    name: str
    packet: bytes
    kind: str
    group: str = ""
    on_done: Callable[["Request"], None] | None = None
    tries: int = 0
    retries: int = 0
    not_before: float = 0.0
    sent_at: float = 0.0
    acked_at: float = 0.0
    seq: int | None = None
    socket: int = 0
    done: bool = False
    cancelled: bool = False
    cancel_sent: bool = False
    reply: Reply | None = None
    error: Exception | None = None
    extra: dict = field(default_factory=dict)


class ViscaSession:
    """The controller side of one VISCA link (one camera address)."""

    def __init__(self, address: int = 1, ip: bool = False, ack_timeout: float = 0.5, retries: int = 3,
                 completion_timeout: float = 30.0, name: str = "visca") -> None:
        self.address = address
        self.ip = ip
        self.ack_timeout = ack_timeout
        self.max_retries = retries
        self.completion_timeout = completion_timeout
        self.name = name
        self.queue: deque[Request] = deque()
        self.awaiting: Request | None = None
        self.executing: dict[int, Request] = {}
        self.errors: list[DeviceError] = []
        self.network_changed = False
        self.last_rx: float | None = None
        self.seq = 0
        self._replies = codec.ReplyParser()
        self._ip = codec.IpParser()

    # ---- requests ------------------------------------------------------------------
    def submit(self, req: Request) -> Request:
        if req.group:
            for old in [q for q in self.queue if q.group == req.group]:
                self.queue.remove(old)
                self._finish(old, cancelled=True)
        self.queue.append(req)
        return req

    def busy(self, group: str) -> bool:
        """Whether a request of `group` is queued, unanswered or executing."""
        return (any(q.group == group for q in self.queue)
                or (self.awaiting is not None and self.awaiting.group == group)
                or any(r.group == group for r in self.executing.values()))

    def pending(self, name: str) -> bool:
        return any(q.name == name for q in self.queue) or (self.awaiting is not None and self.awaiting.name == name)

    def take_errors(self) -> list[DeviceError]:
        errs, self.errors = self.errors, []
        return errs

    # ---- bytes in --------------------------------------------------------------------
    def feed(self, data: bytes, now: float) -> None:
        if not data:
            return
        if not self.ip:
            for reply in self._replies.feed(data):
                self._on_reply(reply, now, None)
            return
        for msg in self._ip.feed(data):
            if msg.ptype == codec.PT_REPLY:
                reply = codec.decode_reply(msg.payload)
                if reply is None:
                    log.debug("%s: unreadable reply payload %s", self.name, msg.payload.hex(" "))
                else:
                    self._on_reply(reply, now, msg.seq)
            elif msg.ptype == codec.PT_CONTROL_REPLY:
                self.last_rx = now
                if self.awaiting is not None and self.awaiting.kind == "control":
                    self._finish(self.awaiting)
            elif msg.ptype == codec.PT_CONTROL:
                self.last_rx = now
                self._on_control(msg, now)
            else:
                log.debug("%s: ignored payload type %#06x from camera", self.name, msg.ptype)

    def _on_control(self, msg: codec.IpMessage, now: float) -> None:
        req = self.awaiting
        if msg.payload == codec.CONTROL_ERROR_SEQUENCE:
            if req is None or (req.seq is not None and msg.seq != req.seq):
                log.info("%s: camera reports a sequence error for message %s", self.name, msg.seq)
                return
            if req.tries > 1 and req.kind == "command":
                # our retransmission of something already executed: its ACK was lost (sheet 11)
                log.info("%s: %s already executed (its ACK was lost)", self.name, req.name)
                self._finish(req)
                return
            log.warning("%s: camera rejected sequence number %s for %s; resetting the sequence",
                        self.name, msg.seq, req.name)
            self.awaiting = None
            req.seq, req.tries = None, 0
            self.queue.appendleft(req)
            self.queue.appendleft(Request("RESET", codec.CONTROL_RESET, "control"))
        elif msg.payload == codec.CONTROL_ERROR_MESSAGE and req is not None:
            self._fail(req, ProtocolError(f"{self.name}: camera says the message type of {req.name} is "
                                          f"abnormal ({req.packet.hex(' ')})"))
        else:
            log.debug("%s: control message %s", self.name, msg.payload.hex(" "))

    def _on_reply(self, r: Reply, now: float, seq: int | None) -> None:
        self.last_rx = now
        req = self.awaiting
        matches = req is not None and (seq is None or req.seq is None or seq == req.seq)
        if r.kind == "ack":
            if matches and req.kind == "command":
                req.socket, req.acked_at = r.socket, now
                self.executing[r.socket] = req
                self.awaiting = None
            else:
                log.debug("%s: unexpected ACK for socket %s", self.name, r.socket)
        elif r.kind == "completion":
            if r.socket in self.executing:
                self._finish(self.executing.pop(r.socket), r)
            elif matches and req.kind == "command":
                self._finish(req, r)  # a completion without an ACK first
            else:
                log.debug("%s: completion for idle socket %s", self.name, r.socket)
        elif r.kind == "answer":
            if matches and req.kind in ("inquiry", "setting"):
                self._finish(req, r)
            else:
                log.debug("%s: unexpected answer %s", self.name, r.raw.hex(" "))
        elif r.kind == "error":
            self._on_error(r, now, req if matches else None)
        elif r.kind in ("address_set", "broadcast"):
            if req is not None and req.kind == "broadcast":
                self._finish(req, r)
        elif r.kind == "echo":
            if req is not None and req.kind != "broadcast":
                self._fail(req, DeviceError(f"{self.name}: no camera at address {self.address} took "
                                            f"{req.name}; it came back round the chain unanswered"))
        elif r.kind == "network_change":
            log.warning("%s: camera reports a network change (power cycle or chain change)", self.name)
            self.network_changed = True

    def _on_error(self, r: Reply, now: float, req: Request | None) -> None:
        code, what = r.error, r.error_name
        if code in (codec.ERR_CANCELLED, codec.ERR_NO_SOCKET):
            if req is not None and req.kind == "cancel":
                self._finish(req, r)
            victim = self.executing.pop(r.socket, None) if code == codec.ERR_CANCELLED else None
            if victim is not None:
                log.debug("%s: %s cancelled in socket %s", self.name, victim.name, r.socket)
                self._finish(victim, r, cancelled=True)
            return
        target = req if code != codec.ERR_NOT_EXECUTABLE else self.executing.pop(r.socket, None) or req
        if target is None:
            log.warning("%s: %s (%s) matched no request", self.name, what, r.raw.hex(" "))
            return
        if target is self.awaiting:
            self.awaiting = None
        if code == codec.ERR_BUFFER_FULL:
            self._retry(target, now, "the camera's command buffer is full")
        elif code == codec.ERR_NOT_EXECUTABLE:
            self._retry(target, now, "the camera cannot execute it now (powered off, initialising?)")
        else:
            hint = {codec.ERR_SYNTAX: "the camera did not accept the command or its values: is `model` right "
                                      "(a D70/D100 in D30 mode takes D30 units)?",
                    codec.ERR_LENGTH: "the message was too long for the camera"}.get(code, "unknown error code")
            self._fail(target, ProtocolError(f"{self.name}: camera answered {target.name} "
                                             f"({target.packet.hex(' ')}) with {what}: {hint}"))

    def _retry(self, req: Request, now: float, why: str) -> None:
        if req.group and any(q.group == req.group for q in self.queue):
            self._finish(req, cancelled=True)  # superseded anyway
            return
        req.retries += 1
        if req.retries > self.max_retries:
            self._fail(req, DeviceError(f"{self.name}: gave up on {req.name} after {self.max_retries} retries: "
                                        f"{why}"))
            return
        log.warning("%s: %s refused (%s); retry %d of %d", self.name, req.name, why, req.retries,
                    self.max_retries)
        req.tries, req.seq, req.socket = 0, None, 0
        req.not_before = now + RETRY_BACKOFF * req.retries
        self.queue.appendleft(req)

    def _finish(self, req: Request, reply: Reply | None = None, cancelled: bool = False) -> None:
        if self.awaiting is req:
            self.awaiting = None
        req.done, req.reply, req.cancelled = True, reply, cancelled
        if req.on_done is not None:
            req.on_done(req)

    def _fail(self, req: Request, exc: DeviceError) -> None:
        log.error("%s", exc)
        req.error = exc
        self.errors.append(exc)
        self._finish(req)

    # ---- bytes out -------------------------------------------------------------------
    def service(self, now: float) -> list[bytes]:
        """Timeouts and retransmissions, then the next message if the rules allow one."""
        out: list[bytes] = []
        req = self.awaiting
        if req is not None and now - req.sent_at > self.ack_timeout:
            if req.tries <= self.max_retries:
                log.warning("%s: no answer to %s after %.2f s; retransmitting (%d of %d)", self.name, req.name,
                            self.ack_timeout, req.tries, self.max_retries)
                out.append(self._transmit(req, now))
            else:
                self.awaiting = None
                self._fail(req, DeviceTimeout(f"{self.name}: no answer to {req.name} after {req.tries} tries "
                                              f"({self.ack_timeout:.2f} s each)"))
                if self.ip:  # a rebooted camera expects a fresh sequence (sheet 11)
                    self.queue.appendleft(Request("RESET", codec.CONTROL_RESET, "control"))
        for sock, ex in list(self.executing.items()):
            if now - ex.acked_at > self.completion_timeout:
                log.warning("%s: %s in socket %s never completed; cancelling it", self.name, ex.name, sock)
                del self.executing[sock]
                self._finish(ex, cancelled=True)
                self.queue.appendleft(Request(f"Cancel socket {sock}", codec.cancel(self.address, sock), "cancel"))
        if self.awaiting is None:
            nxt = self._next(now)
            if nxt is not None:
                out.append(self._transmit(nxt, now))
        return out

    def _next(self, now: float) -> Request | None:
        for req in list(self.queue):
            if req.not_before > now:
                continue
            if req.kind == "command" and len(self.executing) >= SOCKETS:
                self._make_room(req)
                continue
            self.queue.remove(req)
            return req
        return None

    def _make_room(self, req: Request) -> None:
        """Both sockets taken: cancel the oldest executing command of the same group (it is superseded)."""
        same = [r for r in self.executing.values() if r.group and r.group == req.group and not r.cancel_sent]
        if same:
            old = min(same, key=lambda r: r.acked_at)
            old.cancel_sent = True
            self.queue.appendleft(Request(f"Cancel {old.name}", codec.cancel(self.address, old.socket), "cancel"))

    def _transmit(self, req: Request, now: float) -> bytes:
        req.tries += 1
        req.sent_at = now
        self.awaiting = req
        if not self.ip:
            return req.packet
        if req.kind == "control":
            self.seq = 0  # the camera's counter restarts at 0; our next message is 1 (sheet 11)
            return codec.reset_message(1)
        if req.seq is None:  # a retransmission keeps its number (sheet 11)
            self.seq = 0 if self.seq >= codec.SEQ_MAX else self.seq + 1
            req.seq = self.seq
        return codec.ip_encode(_PTYPE.get(req.kind, codec.PT_COMMAND), req.seq, req.packet)

    def idle(self) -> bool:
        return self.awaiting is None and not self.queue and not self.executing
