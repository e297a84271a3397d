"""The network's messages and their wire form: JSON objects, optionally signed with the network's shared key.

Every message names its type and sender; `decode` refuses anything that is
not one of these with all its fields of the right type (a MessageError
naming what was wrong), so garbage from the wire never reaches an agent.
With a key, `encode` wraps the message as {"m": message, "sig": HMAC-SHA256}
and `decode` drops messages whose signature does not verify: a robot then
takes guidance only from agents that hold its network's key.
"""

from __future__ import annotations

import hashlib
import hmac
import json
from dataclasses import MISSING, asdict, dataclass, fields


class MessageError(ValueError):
    """A payload that is not a valid network message (or not signed by the network's key)."""


@dataclass(frozen=True)
class Sighting:
    """A camera saw a robot at time t (the frame's capture time), in cell (col, row) at pixel (u, v)."""

    sender: str
    t: float
    robot: str
    u: float
    v: float
    cell: tuple[int, int]
    heading: float
    front_known: bool


@dataclass(frozen=True)
class Call:
    """A call event (a person waving, or a request): robots are wanted at `caller`'s pixel (u, v)."""

    sender: str
    t: float
    call_id: str
    caller: str
    u: float
    v: float


@dataclass(frozen=True)
class Request:
    """Anyone on the network asking for a robot at a camera's pixel: the camera turns it into a call."""

    sender: str
    t: float
    camera: str
    u: float
    v: float


@dataclass(frozen=True)
class Answer:
    """A robot's answer to a call: accepted (it is free) or declined (busy)."""

    sender: str
    t: float
    call_id: str
    robot: str
    accept: bool


@dataclass(frozen=True)
class Probe:
    """Route back-propagation: the cameras from the one seeing `robot` so far, passed neighbour to neighbour."""

    sender: str
    t: float
    call_id: str
    robot: str
    path: tuple[str, ...]
    to: str


@dataclass(frozen=True)
class Route:
    """The caller's choice: `robot` goes through `path` (cameras, first sees it now, last is the caller)."""

    sender: str
    t: float
    call_id: str
    robot: str
    path: tuple[str, ...]
    u: float
    v: float


@dataclass(frozen=True)
class Guidance:
    """A camera on the route to a robot: turn by `bearing` (rad, left positive) from your heading at time t."""

    sender: str
    t: float
    robot: str
    call_id: str
    leg: int
    bearing: float
    arrived: bool = False


TYPES: dict[str, type] = {c.__name__.lower(): c for c in (Sighting, Call, Request, Answer, Probe, Route, Guidance)}


def _to_wire(msg) -> dict:
    d = asdict(msg)
    d["type"] = type(msg).__name__.lower()
    return d


def _check(d: dict):
    if not isinstance(d, dict):
        raise MessageError(f"expected a JSON object, got {type(d).__name__}")
    kind = d.get("type")
    cls = TYPES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise MessageError(f"unknown message type {kind!r}, expected one of {sorted(TYPES)}")
    args = {}
    for f in fields(cls):
        if f.name not in d:
            if f.default is not MISSING:
                continue
            raise MessageError(f"{kind}: missing field {f.name!r}")
        v = d[f.name]
        want = f.type
        ok = True
        if want == "str":
            ok = isinstance(v, str)
        elif want == "float":
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and v == v and abs(v) != float("inf")
            v = float(v) if ok else v
        elif want == "bool":
            ok = isinstance(v, bool)
        elif want == "int":
            ok = isinstance(v, int) and not isinstance(v, bool)
        elif want == "tuple[int, int]":
            ok = (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool)
                                                                for x in v))
            v = tuple(v) if ok else v
        elif want == "tuple[str, ...]":
            ok = isinstance(v, list) and all(isinstance(x, str) for x in v) and len(v) <= 64
            v = tuple(v) if ok else v
        if not ok:
            raise MessageError(f"{kind}.{f.name}: {v!r} is not a {want}")
        args[f.name] = v
    return cls(**args)


def encode(msg, key: bytes | None = None) -> bytes:
    """The message as UTF-8 JSON; with a key, wrapped with its HMAC-SHA256 signature."""
    body = json.dumps(_to_wire(msg), separators=(",", ":"), sort_keys=True)
    if key is None:
        return body.encode()
    sig = hmac.new(key, body.encode(), hashlib.sha256).hexdigest()
    return json.dumps({"m": body, "sig": sig}, separators=(",", ":")).encode()


def decode(payload: bytes, key: bytes | None = None):
    """A message from its wire form; MessageError for garbage, a wrong type, or (with a key) a bad signature."""
    try:
        d = json.loads(payload)
    except (ValueError, UnicodeDecodeError) as e:
        raise MessageError(f"not JSON: {e}") from None
    if key is not None:
        if not (isinstance(d, dict) and isinstance(d.get("m"), str) and isinstance(d.get("sig"), str)):
            raise MessageError("unsigned message on a signed network")
        want = hmac.new(key, d["m"].encode(), hashlib.sha256).hexdigest()
        if not hmac.compare_digest(want, d["sig"]):
            raise MessageError("bad signature: not from this network")
        try:
            d = json.loads(d["m"])
        except ValueError as e:
            raise MessageError(f"signed body is not JSON: {e}") from None
    return _check(d)
