"""MAVLink framing, decoding and encoding for the PWM board driver: pure, no I/O.

The message definitions, CRC_EXTRA table, X.25 CRC, payload packing and
signing come from pymavlink's generated `ardupilotmega` dialect (MAVLink 2,
reads MAVLink 1 too). The frame hunter is our own: pymavlink's parser, on a
corrupt frame, throws away the whole length the bad header claimed, which can
swallow the good frames behind it. Here a frame that fails its checks costs
one byte, and a later complete, valid frame is found even while a bogus
header is still waiting for bytes (sheet section 1.4: "on any failure discard
the magic byte and hunt again from the next byte").
"""

from __future__ import annotations

import hashlib
import logging
import re
from typing import Iterable

from pymavlink.dialects.v10 import ardupilotmega as mavlink_v1
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from drivers.mavlink_pwm import models

log = logging.getLogger(__name__)

MAGIC_V1 = 0xFE  # [mavlink.io "Packet Serialization"]
MAGIC_V2 = 0xFD
HEADER_V1 = 6
HEADER_V2 = 10
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_FRAME = HEADER_V2 + 255 + 2 + SIGNATURE_LEN

Message = mavlink.MAVLink_message
MAVError = mavlink.MAVError


def crc16(data: bytes | bytearray) -> int:
    """CRC-16/MCRF4XX as MAVLink uses it (pymavlink's implementation)."""
    return mavlink.x25crc(bytearray(data)).crc


def key_from_secret(text: str) -> bytes:
    """A 32-byte signing key from what a user keeps in a file or variable.

    64 hex digits are taken as the key itself; anything else is a passphrase
    hashed with SHA-256, as MAVProxy's `signing setup <passphrase>` does.
    """
    text = text.strip()
    if not text:
        raise ValueError("empty signing secret")
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def signing_timestamp(unix_time: float) -> int:
    """MAVLink signing time: 10 us units since 2015-01-01 UTC [mavlink.io "Message Signing"]."""
    return max(0, int((unix_time - models.SIGNING_EPOCH_UNIX) * 100_000))


class _Sink:
    """The `file` pymavlink writes packed frames to; we hand the bytes to whoever does the I/O."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.chunks.append(bytes(data))

    def take(self) -> bytes:
        out = b"".join(self.chunks)
        self.chunks.clear()
        return out


def frame_status(buf: bytes | bytearray, i: int) -> tuple[str, int]:
    """Check the frame starting at `buf[i]`: ("ok", length), ("need", 0) or ("bad", 0).

    "ok" means magic, known message id, length and CRC (with CRC_EXTRA) all
    check; the signature, if any, is checked later by the decoder.
    """
    n = len(buf) - i
    magic = buf[i]
    if magic == MAGIC_V1:
        if n < HEADER_V1:
            return "need", 0
        plen = buf[i + 1]
        msgid = buf[i + 5]
        hdr, total = HEADER_V1, plen + HEADER_V1 + 2
    elif magic == MAGIC_V2:
        if n < HEADER_V2:
            return "need", 0
        plen = buf[i + 1]
        incompat = buf[i + 2]
        if incompat & ~IFLAG_SIGNED:  # unknown incompatible flag: drop [sheet 1.2]
            return "bad", 0
        msgid = buf[i + 7] | (buf[i + 8] << 8) | (buf[i + 9] << 16)
        hdr = HEADER_V2
        total = plen + HEADER_V2 + 2 + (SIGNATURE_LEN if incompat & IFLAG_SIGNED else 0)
    else:
        return "bad", 0
    cls = mavlink.mavlink_map.get(msgid)
    if cls is None:  # unknown id: its CRC cannot be checked, so it cannot be trusted [sheet 1.3]
        return "bad", 0
    if plen == 0 and magic == MAGIC_V2:  # MAVLink 2 keeps at least one payload byte [sheet 1.4]
        return "bad", 0
    if n < total:
        return "need", 0
    body = bytearray(buf[i + 1:i + hdr + plen])
    body.append(cls.crc_extra)
    got = buf[i + hdr + plen] | (buf[i + hdr + plen + 1] << 8)
    if crc16(body) != got:
        return "bad", 0
    return "ok", total


class MavCodec:
    """Byte-fed MAVLink parser plus encoder for one link end.

    `feed(data)` accepts any chunking and returns the messages completed so
    far; garbage, corrupt frames and (with a key) unsigned or wrongly signed
    frames are counted and skipped. The `encode_*`/`*_bytes` helpers return
    the bytes of one frame for the caller to write.
    """

    def __init__(self, source_system: int = 255, source_component: int = 190) -> None:
        self._sink = _Sink()
        self.mav = mavlink.MAVLink(self._sink, srcSystem=source_system, srcComponent=source_component)
        self._mav_v1 = mavlink_v1.MAVLink(self._sink, srcSystem=source_system, srcComponent=source_component)
        self._buf = bytearray()
        self.garbage_bytes = 0
        self.bad_frames = 0
        self.rejected = 0  # frames that checked but failed to decode (bad signature, unsigned on a signed link)
        self.frames = 0
        self.force_v1 = False  # answer a MAVLink 1-only board in MAVLink 1 (never when signing)

    # ---- signing ---------------------------------------------------------
    def setup_signing(self, key: bytes, link_id: int = 0, timestamp: int = 0) -> None:
        """Sign everything sent and accept only frames signed with `key` (no unsigned exceptions)."""
        if len(key) != 32:
            raise ValueError(f"signing key must be 32 bytes, got {len(key)}")
        s = self.mav.signing
        s.secret_key = key
        s.link_id = link_id
        s.timestamp = timestamp
        s.sign_outgoing = True
        s.allow_unsigned_callback = None

    @property
    def signing(self) -> bool:
        return self.mav.signing.secret_key is not None

    # ---- parsing ---------------------------------------------------------
    def feed(self, data: bytes | bytearray) -> list[Message]:
        """Add bytes; return every message completed, in order."""
        buf = self._buf
        buf.extend(data)
        out: list[Message] = []
        i = 0
        n = len(buf)
        while i < n:
            if buf[i] != MAGIC_V1 and buf[i] != MAGIC_V2:
                j = _next_magic(buf, i + 1)
                self.garbage_bytes += j - i
                i = j
                continue
            status, length = frame_status(buf, i)
            if status == "ok":
                self._decode(bytes(buf[i:i + length]), out)
                i += length
            elif status == "bad":
                self.bad_frames += 1
                i += 1
            else:  # incomplete: maybe a bogus header; look for a complete valid frame behind it
                j = self._lookahead(buf, i + 1)
                if j is None:
                    break
                self.bad_frames += 1
                i = j
        del buf[:i]
        return out

    def _lookahead(self, buf: bytearray, start: int) -> int | None:
        j = _next_magic(buf, start)
        while j < len(buf):
            if frame_status(buf, j)[0] == "ok":
                return j
            j = _next_magic(buf, j + 1)
        return None

    def _decode(self, frame: bytes, out: list[Message]) -> None:
        try:
            msg = self.mav.decode(bytearray(frame))
        except MAVError as exc:
            self.rejected += 1
            log.debug("rejected frame (%s): %s", exc, frame.hex(" "))
            return
        self.frames += 1
        msg.wire_version = 1 if frame[0] == MAGIC_V1 else 2
        out.append(msg)

    @property
    def pending(self) -> int:
        """Bytes held back waiting for the rest of a frame."""
        return len(self._buf)

    # ---- encoding --------------------------------------------------------
    def encode(self, msg: Message) -> bytes:
        """Pack one message (MAVLink 2, signed if set up, or MAVLink 1 when `force_v1`); seq advances per frame.

        MAVLink 1 goes through pymavlink's v1.0 dialect: the v2.0 dialect's `force_mavlink1` keeps the
        extension fields in the payload (an RC_CHANNELS_OVERRIDE of 38 bytes, not 18), which a
        MAVLink 1 receiver need not accept [sheet 1.4: MAVLink 1 carries only the base fields].
        """
        if self.force_v1 and not self.signing:
            cls = getattr(mavlink_v1, type(msg).__name__)
            old = cls(**{name: getattr(msg, name) for name in cls.fieldnames})
            self._mav_v1.seq = self.mav.seq
            self._mav_v1.send(old)
            self.mav.seq = self._mav_v1.seq
            return self._sink.take()
        self.mav.send(msg)
        return self._sink.take()

    def heartbeat_bytes(self, mav_type: int = models.MAV_TYPE_GCS,
                        autopilot: int = models.MAV_AUTOPILOT_INVALID, system_status: int = 4) -> bytes:
        return self.encode(self.mav.heartbeat_encode(mav_type, autopilot, 0, 0, system_status))

    def command_long_bytes(self, target_system: int, target_component: int, command: int,
                           params: Iterable[float] = ()) -> bytes:
        p = list(params) + [0.0] * 7
        return self.encode(self.mav.command_long_encode(target_system, target_component, command, 0, *p[:7]))

    def rc_override_bytes(self, target_system: int, target_component: int, channels: dict[int, int]) -> bytes:
        """One RC_CHANNELS_OVERRIDE setting only `channels` (1-based -> us); every other channel is "ignore".

        Channels 1-8 not named get 65535 (ignore, keep previous), 9-18 get 0 (ignore) [sheet 5.2].
        MAVLink 1 carries channels 1-8 only.
        """
        if self.force_v1 and any(ch > 8 for ch in channels):
            raise ValueError("RC channels 9-18 need MAVLink 2; this board speaks MAVLink 1")
        vals = [models.RC_IGNORE_1_8] * 8 + [models.RC_IGNORE_9_18] * 10
        for ch, us in channels.items():
            if not 1 <= ch <= 18:
                raise ValueError(f"RC channel {ch} out of 1..18")
            vals[ch - 1] = int(us)
        return self.encode(self.mav.rc_channels_override_encode(target_system, target_component, *vals))

    def set_message_interval_bytes(self, target_system: int, target_component: int, msg_id: int,
                                   interval_s: float) -> bytes:
        """MAV_CMD_SET_MESSAGE_INTERVAL (511): param2 in us, -1 disables [mavlink common.xml]."""
        us = -1.0 if interval_s < 0 else interval_s * 1e6
        return self.command_long_bytes(target_system, target_component, models.CMD_SET_MESSAGE_INTERVAL,
                                       (float(msg_id), us))

    def param_request_read_bytes(self, target_system: int, target_component: int, name: str) -> bytes:
        """PARAM_REQUEST_READ by name (param_index -1 = use the name) [mavlink common.xml]; the board answers
        with a PARAM_VALUE."""
        return self.encode(self.mav.param_request_read_encode(target_system, target_component, _param_id(name), -1))


def _param_id(name: str) -> bytes:
    raw = name.encode("ascii")
    if not 1 <= len(raw) <= 16:
        raise ValueError(f"MAVLink parameter name {name!r}: expected 1..16 ASCII characters")
    return raw


def _next_magic(buf: bytearray, start: int) -> int:
    """Index of the next FE/FD byte at or after `start`, or len(buf)."""
    a = buf.find(MAGIC_V1, start)
    b = buf.find(MAGIC_V2, start)
    if a < 0:
        return b if b >= 0 else len(buf)
    if b < 0:
        return a
    return min(a, b)

