"""Fake VISCA camera firmware cores: serial/raw-TCP framing and Sony VISCA-over-IP framing.

Both follow fakes.runner's core contract (`feed(data, now)`, `poll(now) ->
list[bytes]`) around one `FakeCamera`. The IP core also offers
`feed_from(data, now, peer)` / `poll_to(now)` so a UDP server can answer
each request at its own source address and port, as the sheet asks
(section 11: reply to the source of each request).
"""

from __future__ import annotations

import logging
import struct
from typing import Any

from fakes.kinematics import WorldView
from fakes.visca.camera import FakeCamera, FakeOptions

log = logging.getLogger(__name__)

# Section 11 payload types.
_COMMAND, _INQUIRY, _REPLY, _SETTING, _CONTROL, _CONTROL_REPLY = 0x0100, 0x0110, 0x0111, 0x0120, 0x0200, 0x0201


class SerialViscaFirmware:
    """A camera on RS-232 (or raw VISCA on TCP, PTZOptics style): split on FF, answer each packet.

    On TCP several clients may talk to the one camera at once
    (`feed_from` / `poll_to`): each has its own framing buffer, and each
    reply goes back to the client whose packet it answers.
    """

    def __init__(self, camera: FakeCamera) -> None:
        self.camera = camera
        self._bufs: dict[Any, bytearray] = {}

    @property
    def received(self):
        return self.camera.received

    def feed(self, data: bytes, now: float) -> None:
        self.feed_from(data, now, None)

    def feed_from(self, data: bytes, now: float, peer: Any) -> None:
        buf = self._bufs.setdefault(peer, bytearray())
        buf.extend(data)
        while True:
            end = buf.find(0xFF)
            if end < 0:
                if len(buf) > 64:  # nothing framed for far too long: drop the noise
                    del buf[:-16]
                return
            packet = bytes(buf[:end + 1])
            del buf[:end + 1]
            start = next((i for i, b in enumerate(packet) if b & 0xF0 == 0x80), None)
            if start is None:
                log.debug("fake visca: dropped noise %s", packet.hex(" "))
                continue
            self.camera.handle(packet[start:], now, tag=peer)

    def forget(self, peer: Any) -> None:
        """A client hung up: drop its half-framed bytes (the camera itself keeps its state)."""
        self._bufs.pop(peer, None)

    def poll(self, now: float) -> list[bytes]:
        return [body for body, _ in self.poll_to(now)]

    def poll_to(self, now: float) -> list[tuple[bytes, Any]]:
        self.camera.advance(now)
        return self.camera.due(now)


class IpViscaFirmware:
    """A Sony VISCA-over-IP camera: 8-byte header, sequence numbers, RESET (section 11)."""

    def __init__(self, camera: FakeCamera) -> None:
        self.camera = camera
        self.last_seq: int | None = None
        self.resets = 0
        self._peer: Any = None
        self._control: list[tuple[bytes, Any]] = []

    @property
    def received(self):
        return self.camera.received

    def _control_reply(self, ptype: int, seq: int, payload: bytes, peer: Any) -> None:
        self._control.append((struct.pack(">HHI", ptype, len(payload), seq) + payload, peer))

    def feed(self, data: bytes, now: float) -> None:
        """One or more whole datagrams (the header's length splits concatenated ones)."""
        self.feed_from(data, now, self._peer)

    def feed_from(self, data: bytes, now: float, peer: Any) -> None:
        self._peer = peer
        view = bytes(data)
        while len(view) >= 8:
            ptype, length, seq = struct.unpack(">HHI", view[:8])
            payload, view = view[8:8 + length], view[8 + length:]
            if len(payload) != length or not 1 <= length <= 16:
                self._control_reply(_CONTROL, seq, b"\x0f\x02", peer)  # abnormal message
                return
            self._message(ptype, seq, payload, now, peer)

    def _message(self, ptype: int, seq: int, payload: bytes, now: float, peer: Any) -> None:
        if ptype == _CONTROL:
            if payload == b"\x01":
                self.last_seq = None  # counter back to 0; the number in the RESET is ignored
                self.resets += 1
                self._control_reply(_CONTROL_REPLY, seq, b"\x01", peer)
            return
        if ptype not in (_COMMAND, _INQUIRY, _SETTING):
            self._control_reply(_CONTROL, seq, b"\x0f\x02", peer)
            return
        if self.last_seq is not None and seq == self.last_seq:
            self._control_reply(_CONTROL, seq, b"\x0f\x01", peer)  # same number again: not executed twice
            return
        self.last_seq = seq
        self.camera.handle(payload, now, tag=(seq, peer), ip=True)

    def poll(self, now: float) -> list[bytes]:
        return [data for data, _ in self.poll_to(now)]

    def poll_to(self, now: float) -> list[tuple[bytes, Any]]:
        self.camera.advance(now)
        out, self._control = self._control, []
        for body, (seq, peer) in self.camera.due(now):
            out.append((struct.pack(">HHI", _REPLY, len(body), seq) + body, peer))
        return out


def make_fake(world: WorldView | None, config: Any = None) -> SerialViscaFirmware | IpViscaFirmware:
    """A fake camera steering `world.head`.

    `config` may be a `FakeOptions`, the driver's config section (its
    `model` and `port` are read: a udp:// port means VISCA-over-IP framing),
    or None for an EVI-D100 on a serial link. An object with `framing =
    "ip"` or `"serial"` forces the framing.
    """
    if isinstance(config, FakeOptions):
        opts, framing = config, config.framing
    else:
        opts = FakeOptions(model=getattr(config, "model", "EVI-D100"))
        framing = "ip" if str(getattr(config, "port", "")).startswith("udp://") else "serial"
    framing = getattr(config, "framing", framing)
    ip = framing == "ip"
    camera = FakeCamera(opts, head=None if world is None else world.head, address=1)
    return IpViscaFirmware(camera) if ip else SerialViscaFirmware(camera)
