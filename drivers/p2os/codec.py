"""P2OS wire format, client side: command encoders, the checksum, a resynchronising framer, packet decoders.

Pure: no I/O, no clock. Facts from /work/shared/docs/protocols/p2os.md
(sections in brackets). A packet is `FA FB count type/command data.. ckH ckL`
where count covers type + data + the 2 checksum bytes [2.1]; the checksum is
a 16-bit sum of big-endian byte pairs with an odd last byte XORed into the
low byte, sent MSB first [2.3]. There is no byte stuffing, so the framer finds
headers by sliding one byte at a time and lets the checksum reject false ones
[8.1].
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from enum import IntEnum

from core.errors import ProtocolError

HEADER = b"\xfa\xfb"
MIN_COUNT = 3  # type byte + 2 checksum bytes [2.1]
MAX_STRING = 199  # ARIA refuses longer string arguments [2.2]

# Argument type bytes [2.5]
ARGINT = 0x3B  # +u16, LSB first
ARGNINT = 0x1B  # -u16: the bytes carry the magnitude (sign-magnitude)
ARGSTR = 0x2B  # length byte, then the characters


class Cmd(IntEnum):
    """Client command numbers [4] (ARIA ArCommands.h)."""

    SYNC0 = 0
    PULSE = 0
    SYNC1 = 1
    OPEN = 1
    SYNC2 = 2
    CLOSE = 2
    POLLING = 3
    ENABLE = 4
    SETA = 5
    SETV = 6
    SETO = 7
    MOVE = 8
    ROTATE = 9
    SETRV = 10
    VEL = 11
    HEAD = 12
    DHEAD = 13
    SAY = 15
    CONFIG = 18
    ENCODER = 19
    RVEL = 21
    DCHEAD = 22
    SETRA = 23
    SONAR = 28
    STOP = 29
    VEL2 = 32
    BUMPSTALL = 44
    HOSTBAUD = 50
    E_STOP = 55
    SOUNDTOG = 92


class PacketType(IntEnum):
    """Robot-to-client packet types [5]."""

    SYNC0 = 0x00
    SYNC1 = 0x01
    SYNC2 = 0x02
    CONFIG = 0x20
    ENCODER = 0x90
    RESET = 0xFF


SIP_TYPES = frozenset(range(0x30, 0x35))  # standard SIP; 0x32 stopped, 0x33 moving [5]
HOST_BAUDS = (9600, 19200, 38400, 57600, 115200)  # HOSTBAUD index -> rate [1]


def checksum(data: bytes) -> int:
    """The P2OS 16-bit checksum over the type/command byte and the data [2.3]."""
    c = 0
    n = len(data)
    for i in range(0, n - 1, 2):
        c = (c + ((data[i] << 8) | data[i + 1])) & 0xFFFF
    if n & 1:
        c ^= data[-1]
    return c


def frame(body: bytes) -> bytes:
    """Wrap `body` (command/type byte + arguments) into a complete packet."""
    body = bytes(body)
    if not body or len(body) + 2 > 255:
        raise ValueError(f"P2OS packet body must be 1..253 bytes, got {len(body)}")
    c = checksum(body)
    return HEADER + bytes([len(body) + 2]) + body + bytes([c >> 8, c & 0xFF])


def encode(cmd: int, arg: int | None = None) -> bytes:
    """A command with no argument or one signed integer argument (sign-magnitude [2.5])."""
    if arg is None:
        return frame(bytes([cmd]))
    arg = int(arg)
    if not -0xFFFF <= arg <= 0xFFFF:
        raise ValueError(f"P2OS command {cmd}: argument {arg} outside -65535..65535")
    kind = ARGINT if arg >= 0 else ARGNINT
    return frame(bytes([cmd, kind]) + struct.pack("<H", abs(arg)))


def encode_str(cmd: int, text: bytes) -> bytes:
    """A string-argument command as ARIA sends it: length byte, characters, trailing NUL [2.5]."""
    text = bytes(text)
    if len(text) > MAX_STRING:
        raise ValueError(f"P2OS command {cmd}: string of {len(text)} bytes, at most {MAX_STRING}")
    return frame(bytes([cmd, ARGSTR, len(text)]) + text + b"\x00")


def encode_vel2(left: int, right: int) -> bytes:
    """VEL2 wheel speeds in Vel2Divisor units (-128..127 each), encoded the way ARIA does [2.5].

    The argument is the s16 (left << 8 | right byte); when negative it is sent
    as ARGNINT plus its magnitude, which every firmware and MobileSim decode.
    """
    for side, val in (("left", left), ("right", right)):
        if not -128 <= val <= 127:
            raise ValueError(f"VEL2 {side} wheel {val} outside -128..127 units")
    raw = ((left & 0xFF) << 8) | (right & 0xFF)
    signed = raw - 0x10000 if raw & 0x8000 else raw
    return encode(Cmd.VEL2, signed)


@dataclass(frozen=True)
class Packet:
    """One framed robot packet: its type byte and the data between type and checksum."""

    type: int
    data: bytes


@dataclass
class Parser:
    """Incremental framer: feed it any chunking of the stream, get back whole packets with good checksums.

    Garbage is skipped; a bad checksum (or a false header inside data) drops
    only the leading `FA` and the search resumes at the next byte [8.1].
    """

    buf: bytearray = field(default_factory=bytearray)
    skipped: int = 0
    bad_checksums: int = 0
    packets: int = 0

    def feed(self, data: bytes) -> list[Packet]:
        self.buf += data
        out: list[Packet] = []
        buf = self.buf
        while True:
            i = buf.find(HEADER)
            if i < 0:
                # keep a trailing FA: it may be the first half of a header
                keep = 1 if buf.endswith(b"\xfa") else 0
                self.skipped += len(buf) - keep
                del buf[: len(buf) - keep]
                break
            if i:
                self.skipped += i
                del buf[:i]
            if len(buf) < 3:
                break
            count = buf[2]
            if count < MIN_COUNT:
                self.skipped += 1
                del buf[:1]
                continue
            end = 3 + count
            if len(buf) < end:
                break
            body = bytes(buf[3:end - 2])
            got = (buf[end - 2] << 8) | buf[end - 1]
            if checksum(body) != got:
                self.bad_checksums += 1
                self.skipped += 1
                del buf[:1]
                continue
            del buf[:end]
            self.packets += 1
            out.append(Packet(body[0], body[1:]))
        return out

    def discard_partial(self) -> int:
        """Drop a half-received packet (the caller saw the line go quiet mid-packet); returns bytes dropped."""
        n = len(self.buf)
        self.buf.clear()
        self.skipped += n
        return n

    @property
    def pending(self) -> int:
        return len(self.buf)


# ---- decoders ---------------------------------------------------------------

class _Reader:
    """Little-endian field reader that yields 0 / "" past the end, as ARIA's does [5.2]."""

    def __init__(self, data: bytes) -> None:
        self.d = data
        self.i = 0

    @property
    def left(self) -> int:
        return len(self.d) - self.i

    def u8(self) -> int:
        if self.i >= len(self.d):
            return 0
        self.i += 1
        return self.d[self.i - 1]

    def s8(self) -> int:
        v = self.u8()
        return v - 256 if v > 127 else v

    def u16(self) -> int:
        if self.left < 2:
            self.i = len(self.d)
            return 0
        (v,) = struct.unpack_from("<H", self.d, self.i)
        self.i += 2
        return v

    def s16(self) -> int:
        v = self.u16()
        return v - 0x10000 if v & 0x8000 else v

    def u32(self) -> int:
        if self.left < 4:
            self.i = len(self.d)
            return 0
        (v,) = struct.unpack_from("<I", self.d, self.i)
        self.i += 4
        return v

    def s32(self) -> int:
        v = self.u32()
        return v - 0x100000000 if v & 0x80000000 else v

    def cstr(self) -> str:
        if self.i >= len(self.d):
            return ""
        j = self.d.find(b"\x00", self.i)
        j = len(self.d) if j < 0 else j
        s = self.d[self.i:j].decode("latin-1")
        self.i = min(len(self.d), j + 1)
        return s


@dataclass(frozen=True)
class Sip:
    """A standard server information packet [5.1], in raw firmware units.

    Tail fields after DIGOUT are None when the firmware did not send them.
    """

    type: int
    xpos: int
    ypos: int
    thpos: int
    lvel: int
    rvel: int
    battery: int  # decivolts
    stallbump: int
    control: int
    flags: int
    compass: int
    sonars: tuple[tuple[int, int], ...]
    grip_state: int | None = None
    anport: int | None = None
    analog: int | None = None
    digin: int | None = None
    digout: int | None = None
    battery_x10: int | None = None
    charge_state: int | None = None
    rotvel: int | None = None  # 0.1 deg/s
    fault_flags: int | None = None
    latvel: int | None = None
    temperature: int | None = None
    state_of_charge: int | None = None

    @property
    def moving(self) -> bool:
        return self.type == 0x33


SIP_FIXED = 19  # bytes of data from XPOS through SONAR COUNT


def decode_sip(p: Packet) -> Sip:
    """Decode a standard SIP; ProtocolError if it is shorter than its own sonar count says."""
    d = p.data
    if len(d) < SIP_FIXED:
        raise ProtocolError(f"P2OS SIP too short: {len(d)} data bytes, need at least {SIP_FIXED}")
    xpos, ypos, thpos, lvel, rvel, battery, stallbump, control, flags, compass, n = struct.unpack_from(
        "<HHhhhBHhHBB", d, 0)
    end = SIP_FIXED + 3 * n
    if len(d) < end:
        raise ProtocolError(f"P2OS SIP claims {n} sonar readings but holds only {len(d) - SIP_FIXED} bytes of them")
    sonars = tuple(struct.unpack_from("<BH", d, SIP_FIXED + 3 * k) for k in range(n))
    r = _Reader(d[end:])
    tail: dict[str, int] = {}
    for name, kind in (("grip_state", "u8"), ("anport", "u8"), ("analog", "u8"), ("digin", "u8"),
                       ("digout", "u8"), ("battery_x10", "u16"), ("charge_state", "u8"), ("rotvel", "s16"),
                       ("fault_flags", "u16"), ("latvel", "s16"), ("temperature", "s8"),
                       ("state_of_charge", "u8")):
        need = 2 if kind.endswith("16") else 1
        if r.left < need:
            break
        tail[name] = getattr(r, kind)()
    return Sip(p.type, xpos, ypos, thpos, lvel, rvel, battery, stallbump, control, flags, compass, sonars, **tail)


def decode_sync2(p: Packet) -> tuple[str, str, str]:
    """Robot name, class and subclass from the SYNC2 reply [3.1]; missing strings come back empty."""
    r = _Reader(p.data)
    return r.cstr(), r.cstr(), r.cstr()


# CONFIGpac fields in order [5.2]; "s" = NUL-terminated string.
_CONFIG_FIELDS = (
    ("robot_class", "s"), ("subclass", "s"), ("serial", "s"), ("unused", "u8"), ("rot_vel_top", "u16"),
    ("trans_vel_top", "u16"), ("rot_acc_top", "u16"), ("trans_acc_top", "u16"), ("pwm_max", "u16"),
    ("name", "s"), ("sip_cycle", "u8"), ("host_baud", "u8"), ("aux1_baud", "u8"), ("has_gripper", "u16"),
    ("front_sonar", "u16"), ("rear_sonar", "u8"), ("low_battery", "u16"), ("rev_count", "u16"),
    ("watchdog", "u16"), ("p2mpacs", "u8"), ("stall_val", "u16"), ("stall_count", "u16"),
    ("joy_vel", "u16"), ("joy_rot_vel", "u16"), ("rot_vel_max", "u16"), ("trans_vel_max", "u16"),
    ("rot_accel", "u16"), ("rot_decel", "u16"), ("rot_kp", "u16"), ("rot_kv", "u16"), ("rot_ki", "u16"),
    ("trans_accel", "u16"), ("trans_decel", "u16"), ("trans_kp", "u16"), ("trans_kv", "u16"),
    ("trans_ki", "u16"), ("front_bumps", "u8"), ("rear_bumps", "u8"), ("charger", "u8"),
    ("sonar_cycle", "u8"), ("autobaud", "u8"), ("gyro_type", "u8"), ("drift_factor", "s16"),
    ("aux2_baud", "u8"), ("aux3_baud", "u8"), ("ticks_mm", "u16"), ("shutdown_volts", "u16"),
    ("firmware", "s"),
)


def decode_config(p: Packet) -> dict[str, int | str]:
    """CONFIGpac fields up to the firmware version string; fields the packet stops short of are absent."""
    r = _Reader(p.data)
    out: dict[str, int | str] = {}
    for name, kind in _CONFIG_FIELDS:
        if r.left <= 0:
            break
        out[name] = r.cstr() if kind == "s" else getattr(r, kind)()
    return out


def decode_encoder(p: Packet) -> tuple[int, int]:
    """Accumulated left and right encoder counts from an ENCODERpac [5.3]."""
    if len(p.data) < 8:
        raise ProtocolError(f"P2OS ENCODER packet too short: {len(p.data)} data bytes, need 8")
    left, right = struct.unpack_from("<ii", p.data, 0)
    return left, right


MAX_SAY_NOTES = 20  # SAY takes up to 20 (duration, tone) pairs (sheet section 3, command 15)


def encode_say(notes: list[tuple[int, int]]) -> bytes:
    """SAY: play (duration in 20 ms units, tone) pairs on the controller's piezo buzzer.

    Tone 0 is a rest, 1-127 a MIDI note, 128-255 (tone - 127) x 32 Hz (ARCOS
    manual). The string carries no trailing NUL (the sheet's byte vector).
    """
    if not 1 <= len(notes) <= MAX_SAY_NOTES:
        raise ValueError(f"SAY: {len(notes)} notes, expected 1..{MAX_SAY_NOTES}")
    body = bytearray()
    for duration, tone in notes:
        if not (0 <= duration <= 255 and 0 <= tone <= 255):
            raise ValueError(f"SAY: note ({duration}, {tone}) outside 0..255")
        body += bytes([duration, tone])
    return frame(bytes([Cmd.SAY, ARGSTR, len(body)]) + bytes(body))
