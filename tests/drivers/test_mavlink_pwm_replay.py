"""Replay of the recorded ArduPilot Rover SITL session (robot -> ground station side) into the driver
over a real pseudo-terminal, in lockstep: what the driver makes of a real board's stream."""

from __future__ import annotations

import json
import math
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.clock import SimClock
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.driver import MavlinkPwmBase
from drivers.pty_pair import PtyPair
from drivers.runner import lockstep

TRACE = Path(__file__).resolve().parents[1] / "data" / "traces" / "mavlink" / "ardurover-skid-sitl-session.jsonl"


class _Sink:
    def __init__(self) -> None:
        self.data = b""

    def write(self, b: bytes) -> None:
        self.data += bytes(b)


def encode_trace() -> tuple[list[dict], list[tuple[float, bytes]]]:
    """Re-encode each recorded message (as board 1/1, MAVLink 2) with its time."""
    events = [json.loads(line) for line in TRACE.read_text().splitlines() if line.strip()]
    sink = _Sink()
    mav = mavlink.MAVLink(sink, 1, 1)
    frames = []
    for e in events:
        cls = getattr(mavlink, f"MAVLink_{e['msg'].lower()}_message")
        fields = {k: (v.encode() if isinstance(v, str) else v) for k, v in e["fields"].items()}
        mav.send(cls(**fields))
        frames.append((e["t"], sink.data))
        sink.data = b""
    return events, frames


def latest(events, kind, t):
    return [e for e in events if e["msg"] == kind and e["t"] <= t][-1]["fields"]


def test_driver_reads_a_real_boards_session():
    events, frames = encode_trace()
    clock, pair, dt = SimClock(), PtyPair(), 0.02
    port = pair.open_driver_port(baudrate=115200, timeout=0.05)
    pending = list(frames)

    def pump() -> None:
        now = clock.advance(dt)
        chunk = b""
        while pending and pending[0][0] <= now:
            chunk += pending.pop(0)[1]
        if chunk:
            pair.write(chunk)
        pair.read()
        pair.settle()

    # a recording cannot answer the parameter requests for the board's scale: the configured calibration it is
    cfg = MavlinkPwmConfig(port="(replay)", arm=False, mode=None, stream_rate_hz=0, heartbeat_timeout=3.0,
                           board_scale=False)
    drv = MavlinkPwmBase(cfg, clock, port=port, runner=lockstep(pump))
    drv.open()
    # It waited for the board to leave INITIALISING (custom_mode 16) before calling it ready.
    first_ready = next(e["t"] for e in events if e["msg"] == "HEARTBEAT" and e["fields"]["custom_mode"] != 16)
    assert first_ready <= clock.now() < first_ready + 0.1
    seen = {}
    while pending:
        pump()
        drv.poll(clock.now())
        seen[round(clock.now(), 2)] = drv.state()
    def at(t: float):
        return seen[min(seen, key=lambda k: abs(k - t))]

    arm_hb = next(e["t"] for e in events if e["msg"] == "HEARTBEAT" and e["fields"]["base_mode"] & 128)
    before = [s for t, s in seen.items() if t < arm_hb - 0.05]
    after = [s for t, s in seen.items() if arm_hb + 0.05 < t < arm_hb + 10]
    assert not any(s.extra["armed"] for s in before) and all(s.extra["armed"] for s in after)
    for t in (10.5, 13.5, 19.0):  # throttle plateau, steering plateau, after the override timeout
        st, servo = at(t), latest(events, "SERVO_OUTPUT_RAW", t)
        assert st.extra["servo_us"][0] == servo["servo1_raw"] and st.extra["servo_us"][2] == servo["servo3_raw"]
        sys_ = latest(events, "SYS_STATUS", t)
        assert abs(st.battery_voltage - sys_["voltage_battery"] / 1000.0) < 0.1
    assert at(10.5).v > 0.2 and abs(at(10.5).w) < 1e-6  # both outputs ~1785: straight ahead
    assert at(13.5).w < -1.0  # 1680 left / 1320 right: a right (clockwise) turn
    assert at(19.0).v == 0.0 and at(19.0).w == 0.0
    assert at(12.0).pose_source == "dead-reckoning" and at(12.0).pose.x > 0.5
    lpos = next(e["t"] for e in events if e["msg"] == "LOCAL_POSITION_NED")
    assert at(lpos + 0.5).pose_source == "board"  # the SITL's EKF pose once it had an origin
    assert not any(s.extra["lost"] for s in seen.values())
    assert math.isclose(drv.state().timestamp, clock.now(), abs_tol=0.2)
    drv.close()
    pair.close()


def test_a_mavlink1_board_is_answered_in_mavlink1():
    from pymavlink.dialects.v10 import ardupilotmega as v1

    clock, pair = SimClock(), PtyPair()
    port = pair.open_driver_port(baudrate=57600, timeout=0.05)
    sink = _Sink()
    board = v1.MAVLink(sink, 1, 1)
    sent = bytearray()
    state = {"next": 0.0}

    def pump() -> None:
        now = clock.advance(0.02)
        if now >= state["next"]:
            board.send(board.heartbeat_encode(10, 3, 1 | 64, 0, 4))
            pair.write(sink.data)
            sink.data = b""
            state["next"] = now + 1.0
        sent.extend(pair.read())
        pair.settle()

    cfg = MavlinkPwmConfig(port="(v1)", arm=False, mode=None, stream_rate_hz=0, board_scale=False)
    drv = MavlinkPwmBase(cfg, clock, port=port, runner=lockstep(pump))
    drv.open()
    before = len(sent)
    drv.drive(0.2, 0.0)
    for _ in range(10):
        pump()
        drv.poll(clock.now())
    after = bytes(sent[before:])
    assert after[:1] == b"\xfe" and b"\xfd" not in after[:1]
    assert drv.info.firmware == "MAVLink 1"
    parsed = v1.MAVLink(None)
    kinds = {m.get_type() for m in parsed.parse_buffer(after) or []}
    assert "RC_CHANNELS_OVERRIDE" in kinds
    drv.close()
    pair.close()
