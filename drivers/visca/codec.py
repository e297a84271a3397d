"""Sony VISCA wire format: command builders, a byte-fed reply parser, and the VISCA-over-IP header.

Pure functions and small parser objects, no I/O. Every fact cites
/work/shared/docs/protocols/visca.md (the "sheet"), whose sections cite the
Sony technical manuals (EVI-D30/D70/D100, SRG-300H for VISCA over IP).

Numbers here are in the camera's native units and sign convention
(+pan = right, +tilt = up, sheet section 6); the driver converts radians.
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass

log = logging.getLogger(__name__)

TERMINATOR = 0xFF  # sheet 2: every packet ends in FF, which never occurs inside one
BROADCAST = 0x88   # sheet 2: controller broadcast header
MAX_PACKET = 16    # sheet 2: header + 1..14 message bytes + FF
MIN_PACKET = 3

# Error codes (sheet 3.1)
ERR_LENGTH = 0x01
ERR_SYNTAX = 0x02
ERR_BUFFER_FULL = 0x03
ERR_CANCELLED = 0x04
ERR_NO_SOCKET = 0x05
ERR_NOT_EXECUTABLE = 0x41
ERROR_NAMES = {
    ERR_LENGTH: "message length error",
    ERR_SYNTAX: "syntax error",
    ERR_BUFFER_FULL: "command buffer full",
    ERR_CANCELLED: "command cancelled",
    ERR_NO_SOCKET: "no socket",
    ERR_NOT_EXECUTABLE: "command not executable",
}

# Pan-tilt drive direction bytes (sheet 5): 01 left/up, 02 right/down, 03 stop.
_PAN_DIR = {-1: 0x01, 0: 0x03, 1: 0x02}   # key: sign in VISCA convention (+ = right)
_TILT_DIR = {1: 0x01, 0: 0x03, -1: 0x02}  # key: sign (+ = up)


def _header(address: int) -> int:
    if not 1 <= address <= 7:
        raise ValueError(f"VISCA camera address {address} out of range, expected 1..7")
    return 0x80 | address


def _byte(value: int, lo: int, hi: int, what: str) -> int:
    if not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"VISCA {what} {value!r} out of range, expected {lo}..{hi}")
    return value


def nibbles(value: int, count: int = 4, signed: bool = True) -> bytes:
    """Split a number into `count` nibbles, most significant first (sheet 0, `0p 0q 0r 0s`)."""
    bits = 4 * count
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
    if not lo <= value <= hi:
        raise ValueError(f"VISCA value {value} does not fit {count} nibbles ({lo}..{hi})")
    value &= (1 << bits) - 1
    return bytes((value >> (4 * (count - 1 - i))) & 0x0F for i in range(count))


def from_nibbles(data: bytes, signed: bool = True) -> int:
    """Join nibble bytes (low half of each byte) back into a number; two's complement if `signed`."""
    value = 0
    for b in data:
        value = (value << 4) | (b & 0x0F)
    bits = 4 * len(data)
    if signed and bits and value >= 1 << (bits - 1):
        value -= 1 << bits
    return value


# ---- commands (sheet 3.3, 4, 5, 8, 9) ------------------------------------------------

def address_set() -> bytes:
    """AddressSet broadcast: the first camera takes address 1 (sheet 4)."""
    return bytes((BROADCAST, 0x30, 0x01, TERMINATOR))


def if_clear(address: int | None = None) -> bytes:
    """IF_Clear to one camera, or broadcast when `address` is None (sheet 3.3)."""
    head = BROADCAST if address is None else _header(address)
    return bytes((head, 0x01, 0x00, 0x01, TERMINATOR))


def cancel(address: int, socket: int) -> bytes:
    """Cancel the command in `socket` (sheet 3.3)."""
    return bytes((_header(address), 0x20 | _byte(socket, 1, 2, "socket"), TERMINATOR))


def power(address: int, on: bool) -> bytes:
    return bytes((_header(address), 0x01, 0x04, 0x00, 0x02 if on else 0x03, TERMINATOR))


def pan_tilt_drive(address: int, pan_speed: int, tilt_speed: int, pan_dir: int, tilt_dir: int) -> bytes:
    """Continuous drive; `pan_dir` +1 right / -1 left / 0 stop, `tilt_dir` +1 up / -1 down / 0 stop (sheet 5)."""
    _byte(pan_speed, 1, 0x18, "pan speed")
    _byte(tilt_speed, 1, 0x18, "tilt speed")
    try:
        pd, td = _PAN_DIR[pan_dir], _TILT_DIR[tilt_dir]
    except KeyError:
        raise ValueError(f"VISCA drive directions must be -1, 0 or 1, got {pan_dir}, {tilt_dir}") from None
    return bytes((_header(address), 0x01, 0x06, 0x01, pan_speed, tilt_speed, pd, td, TERMINATOR))


def pan_tilt_stop(address: int, pan_speed: int = 1, tilt_speed: int = 1) -> bytes:
    """Drive Stop; the speed bytes must still be valid (sheet 5)."""
    return pan_tilt_drive(address, pan_speed, tilt_speed, 0, 0)


def _position(sub: int, address: int, pan_speed: int, tilt_speed: int, pan: int, tilt: int) -> bytes:
    _byte(pan_speed, 1, 0x18, "pan speed")
    _byte(tilt_speed, 1, 0x18, "tilt speed")
    return (bytes((_header(address), 0x01, 0x06, sub, pan_speed, tilt_speed))
            + nibbles(pan) + nibbles(tilt) + bytes((TERMINATOR,)))


def absolute_position(address: int, pan_speed: int, tilt_speed: int, pan: int, tilt: int) -> bytes:
    """AbsolutePosition, 15 bytes, positions signed 16-bit native units (sheet 5, 6)."""
    return _position(0x02, address, pan_speed, tilt_speed, pan, tilt)


def relative_position(address: int, pan_speed: int, tilt_speed: int, pan: int, tilt: int) -> bytes:
    return _position(0x03, address, pan_speed, tilt_speed, pan, tilt)


def home(address: int) -> bytes:
    return bytes((_header(address), 0x01, 0x06, 0x04, TERMINATOR))


def pan_tilt_reset(address: int) -> bytes:
    return bytes((_header(address), 0x01, 0x06, 0x05, TERMINATOR))


def zoom_stop(address: int) -> bytes:
    return bytes((_header(address), 0x01, 0x04, 0x07, 0x00, TERMINATOR))


def zoom_tele(address: int, speed: int | None = None) -> bytes:
    """Zoom toward tele; `speed` 0..7 for the variable form, None for the standard speed (sheet 8)."""
    arg = 0x02 if speed is None else 0x20 | _byte(speed, 0, 7, "zoom speed")
    return bytes((_header(address), 0x01, 0x04, 0x07, arg, TERMINATOR))


def zoom_wide(address: int, speed: int | None = None) -> bytes:
    arg = 0x03 if speed is None else 0x30 | _byte(speed, 0, 7, "zoom speed")
    return bytes((_header(address), 0x01, 0x04, 0x07, arg, TERMINATOR))


def zoom_direct(address: int, position: int) -> bytes:
    return bytes((_header(address), 0x01, 0x04, 0x47)) + nibbles(position, signed=False) + bytes((TERMINATOR,))


def focus_stop(address: int) -> bytes:
    """Focus Stop (sheet 8)."""
    return bytes((_header(address), 0x01, 0x04, 0x08, 0x00, TERMINATOR))


def focus_far(address: int, speed: int | None = None) -> bytes:
    """Focus toward far; `speed` 0..7 for the variable form, None for the standard speed (sheet 8)."""
    arg = 0x02 if speed is None else 0x20 | _byte(speed, 0, 7, "focus speed")
    return bytes((_header(address), 0x01, 0x04, 0x08, arg, TERMINATOR))


def focus_near(address: int, speed: int | None = None) -> bytes:
    arg = 0x03 if speed is None else 0x30 | _byte(speed, 0, 7, "focus speed")
    return bytes((_header(address), 0x01, 0x04, 0x08, arg, TERMINATOR))


def focus_direct(address: int, position: int) -> bytes:
    """Focus Direct to a native position (sheet 8: 1000 far .. the model's near end)."""
    return bytes((_header(address), 0x01, 0x04, 0x48)) + nibbles(position, signed=False) + bytes((TERMINATOR,))


def focus_auto(address: int, on: bool | None) -> bytes:
    """Auto focus on (True), manual (False) or toggle (None) (sheet 8)."""
    arg = 0x10 if on is None else 0x02 if on else 0x03
    return bytes((_header(address), 0x01, 0x04, 0x38, arg, TERMINATOR))


def focus_one_push(address: int) -> bytes:
    """One-push AF trigger (sheet 8, [libvisca `libvisca.h`])."""
    return bytes((_header(address), 0x01, 0x04, 0x18, 0x01, TERMINATOR))


def pan_tilt_limit_set(address: int, up_right: bool, pan: int, tilt: int) -> bytes:
    """Pan-tiltLimitSet of one corner, native units: `up_right` True = UpRight, False = DownLeft (sheet 5)."""
    return (bytes((_header(address), 0x01, 0x06, 0x07, 0x00, 0x01 if up_right else 0x00))
            + nibbles(pan) + nibbles(tilt) + bytes((TERMINATOR,)))


def pan_tilt_limit_clear(address: int, up_right: bool) -> bytes:
    """Pan-tiltLimitClear of one corner: the position field is 7FFF, 7FFF (sheet 5)."""
    return (bytes((_header(address), 0x01, 0x06, 0x07, 0x01, 0x01 if up_right else 0x00))
            + nibbles(0x7FFF) + nibbles(0x7FFF) + bytes((TERMINATOR,)))


def focus_position_inquiry(address: int) -> bytes:
    return bytes((_header(address), 0x09, 0x04, 0x48, TERMINATOR))


def focus_mode_inquiry(address: int) -> bytes:
    return bytes((_header(address), 0x09, 0x04, 0x38, TERMINATOR))


def version_inquiry(address: int) -> bytes:
    return bytes((_header(address), 0x09, 0x00, 0x02, TERMINATOR))


def power_inquiry(address: int) -> bytes:
    return bytes((_header(address), 0x09, 0x04, 0x00, TERMINATOR))


def zoom_position_inquiry(address: int) -> bytes:
    return bytes((_header(address), 0x09, 0x04, 0x47, TERMINATOR))


def pan_tilt_position_inquiry(address: int) -> bytes:
    return bytes((_header(address), 0x09, 0x06, 0x12, TERMINATOR))


# ---- replies (sheet 3.1, 4, 9) -------------------------------------------------------

@dataclass(frozen=True)
class Reply:
    """One packet from the camera side of the link.

    kind: "ack", "completion" (socket 1..2), "answer" (socket-0 completion:
    inquiry answer or IF_Clear reply; `data` holds the bytes between `z0 50`
    and FF), "error" (`error` holds the code), "network_change",
    "address_set" (`data[0]` = next free address), "broadcast" (another
    broadcast back round the ring) or "echo" (a controller packet that came
    back unclaimed).
    """

    kind: str
    sender: int
    socket: int = 0
    data: bytes = b""
    error: int | None = None
    raw: bytes = b""

    @property
    def error_name(self) -> str:
        return ERROR_NAMES.get(self.error or 0, f"error {self.error:#04x}" if self.error is not None else "")


def decode_reply(packet: bytes) -> Reply | None:
    """Classify one FF-terminated packet; None if it is not a well-formed camera-side packet."""
    n = len(packet)
    if n < MIN_PACKET or n > MAX_PACKET or packet[-1] != TERMINATOR or TERMINATOR in packet[:-1]:
        return None
    head, body = packet[0], packet[1:-1]
    if head == BROADCAST:
        if n == 4 and body[0] == 0x30 and 1 <= body[1] <= 8:
            return Reply("address_set", 0, data=bytes(body[1:]), raw=packet)
        if all(b < 0x80 for b in body):
            return Reply("broadcast", 0, data=bytes(body), raw=packet)
        return None
    if 0x81 <= head <= 0x87:
        return Reply("echo", head & 0x07, data=bytes(body), raw=packet) if all(b < 0x80 for b in body) else None
    if head & 0x8F != 0x80 or not 0x90 <= head <= 0xF0:
        return None
    sender = (head >> 4) - 8  # 9x -> camera 1 ... Fx -> camera 7
    kind, sock = body[0] >> 4, body[0] & 0x0F
    if kind == 0x4 and n == 3 and sock:
        return Reply("ack", sender, sock, raw=packet)
    if kind == 0x5:
        if sock:
            return Reply("completion", sender, sock, raw=packet) if n == 3 else None
        return Reply("answer", sender, 0, data=bytes(body[1:]), raw=packet)
    if kind == 0x6 and n == 4 and body[1] < 0x80:
        return Reply("error", sender, sock, error=body[1], raw=packet)
    if body[0] == 0x38 and n == 3:
        return Reply("network_change", sender, raw=packet)
    return None


class ReplyParser:
    """Byte-fed framer for the camera side: any chunking, skips garbage, resynchronises.

    Splits on FF (sheet 2); a candidate that is not a well-formed packet is
    retried from each later header byte inside it, so garbage that lacks a
    terminator cannot swallow the good packet behind it.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.dropped = 0  # bytes skipped as garbage, for diagnostics

    def feed(self, data: bytes) -> list[Reply]:
        out: list[Reply] = []
        self._buf.extend(data)
        while True:
            end = self._buf.find(TERMINATOR)
            if end < 0:
                if len(self._buf) > 4 * MAX_PACKET:  # no terminator for far too long: keep the tail
                    cut = len(self._buf) - MAX_PACKET
                    self.dropped += cut
                    del self._buf[:cut]
                return out
            candidate = bytes(self._buf[:end + 1])
            del self._buf[:end + 1]
            reply = None
            for start in range(len(candidate) - 2):
                if candidate[start] & 0x80 and len(candidate) - start <= MAX_PACKET:
                    reply = decode_reply(candidate[start:])
                    if reply is not None:
                        self.dropped += start
                        break
            if reply is None:
                self.dropped += len(candidate)
                log.debug("VISCA: skipped garbage %s", candidate.hex(" "))
            else:
                out.append(reply)

    def reset(self) -> None:
        self._buf.clear()


def parse_pan_tilt(data: bytes) -> tuple[int, int]:
    """Pan, tilt (native units) from a position answer's 8 data bytes (sheet 6, 9: 4 + 4 nibbles)."""
    if len(data) != 8:
        raise ValueError(f"VISCA pan-tilt position answer has {len(data)} data bytes, expected 8")
    return from_nibbles(data[:4]), from_nibbles(data[4:])


def parse_zoom(data: bytes) -> int:
    if len(data) != 4:
        raise ValueError(f"VISCA zoom position answer has {len(data)} data bytes, expected 4")
    return from_nibbles(data, signed=False)


def parse_version(data: bytes) -> tuple[int, int, int, int]:
    """Vendor, model, ROM revision, max socket from the version answer (sheet 4: plain bytes)."""
    if len(data) != 7:
        raise ValueError(f"VISCA version answer has {len(data)} data bytes, expected 7")
    vendor, model, rom = struct.unpack(">HHH", data[:6])
    return vendor, model, rom, data[6]


# ---- VISCA over IP (sheet 11) --------------------------------------------------------

PT_COMMAND = 0x0100
PT_INQUIRY = 0x0110
PT_REPLY = 0x0111
PT_SETTING = 0x0120
PT_CONTROL = 0x0200
PT_CONTROL_REPLY = 0x0201
PAYLOAD_TYPES = (PT_COMMAND, PT_INQUIRY, PT_REPLY, PT_SETTING, PT_CONTROL, PT_CONTROL_REPLY)
IP_HEADER = 8
SEQ_MAX = 0xFFFFFFFF  # sequence numbers wrap to 0 after this
CONTROL_RESET = b"\x01"
CONTROL_ERROR_SEQUENCE = b"\x0f\x01"
CONTROL_ERROR_MESSAGE = b"\x0f\x02"


@dataclass(frozen=True)
class IpMessage:
    ptype: int
    seq: int
    payload: bytes


def ip_encode(ptype: int, seq: int, payload: bytes) -> bytes:
    """The 8-byte big-endian header then the payload (sheet 11)."""
    if ptype not in PAYLOAD_TYPES:
        raise ValueError(f"VISCA over IP payload type {ptype:#06x} unknown")
    if not 1 <= len(payload) <= MAX_PACKET:
        raise ValueError(f"VISCA over IP payload of {len(payload)} bytes, expected 1..16")
    if not 0 <= seq <= SEQ_MAX:
        raise ValueError(f"VISCA over IP sequence number {seq} out of range")
    return struct.pack(">HHI", ptype, len(payload), seq) + bytes(payload)


def reset_message(seq: int = 1) -> bytes:
    """Sequence-number RESET control command; the camera ignores the number (sheet 11)."""
    return ip_encode(PT_CONTROL, seq, CONTROL_RESET)


class IpParser:
    """Framer for a stream of VISCA-over-IP messages (datagrams may arrive concatenated).

    A header whose type or length is impossible is skipped one byte at a
    time until a plausible header appears again.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.dropped = 0

    def feed(self, data: bytes) -> list[IpMessage]:
        out: list[IpMessage] = []
        self._buf.extend(data)
        while len(self._buf) >= IP_HEADER:
            ptype, length, seq = struct.unpack(">HHI", bytes(self._buf[:IP_HEADER]))
            if ptype not in PAYLOAD_TYPES or not 1 <= length <= MAX_PACKET:
                del self._buf[0]
                self.dropped += 1
                continue
            if len(self._buf) < IP_HEADER + length:
                break
            payload = bytes(self._buf[IP_HEADER:IP_HEADER + length])
            del self._buf[:IP_HEADER + length]
            out.append(IpMessage(ptype, seq, payload))
        return out

    def reset(self) -> None:
        self._buf.clear()
