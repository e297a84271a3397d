"""Read a recording, also one cut short: every message up to the last complete chunk, decoded.

Why a streaming read: a file whose writer died has no footer or index, so
the indexed reader refuses it; reading records in order from the start
needs neither, and a chunk that was being written when the power went is
simply where the data ends (`truncated` says so).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from core.errors import RobotError


@dataclass
class Message:
    topic: str
    log_time: int  # ns on the robot's clock
    data: Any  # dict for JSON channels, the protobuf message for protobuf ones
    schema: str


@dataclass
class Recording:
    """What `read_recording` found: messages in file order, metadata, and whether the file ended early."""

    path: Path
    messages: list[Message] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: bool = False
    error: str = ""

    def topic(self, name: str) -> list[Message]:
        return [m for m in self.messages if m.topic == name]

    def by_tick(self, name: str) -> dict[int, dict]:
        return {m.data["tick"]: m.data for m in self.messages if m.topic == name}


def iter_messages(path: str | Path, topics: set[str] | None = None, state: Recording | None = None
                  ) -> Iterator[Message]:
    """Messages in file order; stops quietly at a cut-short end (recorded in `state.truncated`)."""
    from mcap.records import Channel, Footer, Message as McapMessage, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap_protobuf.decoder import DecoderFactory

    p = Path(path)
    try:
        f = open(p, "rb")
    except OSError as exc:
        raise RobotError(f"{p}: cannot open the recording ({exc.strerror})") from exc
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Any] = {}
    factory = DecoderFactory()
    footer = False
    with f:
        reader = StreamReader(f, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Metadata):
                    if state is not None:
                        state.metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Footer):
                    footer = True
                elif isinstance(rec, McapMessage):
                    ch = channels[rec.channel_id]
                    if topics is not None and ch.topic not in topics:
                        continue
                    schema = schemas.get(ch.schema_id)
                    if ch.message_encoding == "json":
                        data = json.loads(rec.data)
                    else:
                        dec = decoders.get(ch.id)
                        if dec is None:
                            dec = decoders[ch.id] = factory.decoder_for(ch.message_encoding, schema)
                        data = dec(rec.data)
                    yield Message(ch.topic, rec.log_time, data, schema.name if schema else "")
        except Exception as exc:  # EndOfFile, InvalidMagic, a CRC or struct error on a cut record
            if state is not None:
                state.truncated, state.error = True, f"{type(exc).__name__}: {exc}"
            return
    if state is not None and not footer:
        state.truncated = True


def read_recording(path: str | Path, topics: set[str] | None = None) -> Recording:
    """The whole recording in memory (fine for minutes of frames; replay streams nothing else)."""
    rec = Recording(Path(path))
    rec.messages = list(iter_messages(path, topics, rec))
    if not rec.messages and not rec.metadata and rec.truncated and "magic" in rec.error.lower():
        raise RobotError(f"{path}: not an MCAP recording ({rec.error})")
    return rec


def decode_image(msg: Any):
    """A foxglove.CompressedImage's pixels as a BGR array (what the camera handed the loop)."""
    import cv2
    import numpy as np

    img = cv2.imdecode(np.frombuffer(msg.data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise RobotError(f"a recorded image ({msg.format}, {len(msg.data)} bytes) does not decode")
    return img


def decode_depth(msg: Any):
    """A foxglove.RawImage 32FC1 depth image back to float32 metres, H x W."""
    import numpy as np

    if msg.encoding != "32FC1":
        raise RobotError(f"a recorded depth image is {msg.encoding!r}, expected 32FC1")
    return np.frombuffer(msg.data, dtype="<f4").reshape(msg.height, msg.width).astype(np.float32)


__all__ = ["Message", "Recording", "iter_messages", "read_recording", "decode_image", "decode_depth"]
