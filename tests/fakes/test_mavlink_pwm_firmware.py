"""The fake MAVLink board: replay-compared with the recorded ArduPilot Rover SITL session, and what
ground stations send besides (parameters, streams, file transfer, odd commands), signing, timeouts."""

from __future__ import annotations

import collections
import json
import statistics
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from fakes.kinematics import EmptyWorld
from fakes.mavlink_pwm.firmware import FakeBoardConfig, make_fake
from fakes.mavlink_pwm.board_config import secret_to_key

TRACE = Path(__file__).resolve().parents[1] / "data" / "traces" / "mavlink" / "ardurover-skid-sitl-session.jsonl"


def hx(s: str) -> bytes:
    return bytes.fromhex(s.replace("|", " ").replace("+", " "))


class Gcs:
    """A ground station at 255/190 talking to the core directly (no pty), with its own pymavlink parser."""

    def __init__(self, core, sysid: int = 255, key: bytes | None = None) -> None:
        self.core = core
        self.out: list[bytes] = []
        self.mav = mavlink.MAVLink(self, srcSystem=sysid, srcComponent=190)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)  # 10 us since 2015
        self.got: list[tuple[float, object]] = []
        self.now = 0.0

    def write(self, data: bytes) -> None:
        self.core.feed(bytes(data), self.now)

    def step(self, now: float) -> None:
        self.now = now
        for pkt in self.core.poll(now):
            for m in self.rx.parse_buffer(pkt) or []:
                self.got.append((now, m))

    def of(self, kind: str, since: float = 0.0, until: float = 1e9):
        return [(t, m) for t, m in self.got if m.get_type() == kind and since <= t < until]


def run_until(g: Gcs, t_end: float, dt: float = 0.01, actions=()) -> None:
    """Step the board to t_end, firing (time, callable) actions when due."""
    todo = sorted(actions, key=lambda a: a[0])
    t = g.now
    while t < t_end:
        t = round(t + dt, 6)
        while todo and todo[0][0] <= t:
            g.now = t
            todo.pop(0)[1]()
        g.step(t)


# ---- replay comparison with the SITL trace -----------------------------------------
def load_trace():
    return [json.loads(line) for line in TRACE.read_text().splitlines() if line.strip()]


def trace_times(trace, kind):
    return [e["t"] for e in trace if e["msg"] == kind]


@pytest.fixture(scope="module")
def replay():
    """Run the fake through the ground station's session as the trace README describes it."""
    trace = load_trace()
    rc = [(e["t"], e["fields"]) for e in trace if e["msg"] == "RC_CHANNELS"]
    t_first_hb = trace_times(trace, "HEARTBEAT")[0]
    t_thr = next(t for t, f in rc if f["chan3_raw"] == 1800) - 0.05
    t_steer = next(t for t, f in rc if f["chan1_raw"] == 1700) - 0.05
    period = (t_steer - t_thr) / 30  # 30 throttle overrides, then 20 steering ones (README: 3 s, 2 s at 10 Hz)
    t_end = t_steer + 20 * period
    acks = [e["t"] for e in trace if e["msg"] == "COMMAND_ACK"]
    core = make_fake(EmptyWorld(), FakeBoardConfig())
    g = Gcs(core)
    g.now = t_first_hb
    g.step(t_first_hb)  # the board's first heartbeat is what the GCS waited for
    actions = [(t_first_hb + 0.02 + k, lambda: g.mav.heartbeat_send(6, 8, 0, 0, 0)) for k in range(22)]
    actions.append((t_first_hb + 0.03, lambda: g.mav.request_data_stream_send(1, 1, 0, 10, 1)))
    actions.append((acks[0] - 0.005, lambda: g.mav.command_long_send(1, 1, 176, 0, 1, 0, 0, 0, 0, 0, 0)))
    actions.append((acks[1] - 0.005, lambda: g.mav.command_long_send(1, 1, 400, 0, 1, 21196, 0, 0, 0, 0, 0)))
    actions.append((acks[2] - 0.005, lambda: g.mav.command_long_send(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0)))
    for k in range(30):
        actions.append((t_thr + k * period, lambda: g.mav.rc_channels_override_send(
            1, 1, 1500, 65535, 1800, 65535, 65535, 65535, 65535, 65535)))
    for k in range(20):
        actions.append((t_steer + k * period, lambda: g.mav.rc_channels_override_send(
            1, 1, 1700, 65535, 1500, 65535, 65535, 65535, 65535, 65535)))
    run_until(g, trace[-1]["t"], actions=actions)
    return trace, g, dict(t_thr=t_thr, t_steer=t_steer, t_end=t_end)


def servo_series(items):
    return [(t, f["servo1_raw"], f["servo3_raw"]) for t, f in items]


def plateau(series, since, until):
    vals = [(a, b) for t, a, b in series if since <= t < until]
    return statistics.median(v[0] for v in vals), statistics.median(v[1] for v in vals)


def ramp_time(series, start, level):
    first = next(t for t, a, _ in series if t >= start and a != 1500)
    reach = next(t for t, a, _ in series if t >= first and a == level)
    return reach - first


def test_replay_heartbeats_match_before_and_after_arming(replay):
    trace, g, _ = replay
    def key(f):
        return (f["type"], f["autopilot"], f["base_mode"], f["custom_mode"], f["system_status"])
    t_arm = [e["t"] for e in trace if e["msg"] == "COMMAND_ACK"][1]
    t_disarm = [e["t"] for e in trace if e["msg"] == "COMMAND_ACK"][2]
    windows = [(0.0, 1.0), (2.0, t_arm), (t_arm + 1.0, t_disarm - 2.0), (t_disarm + 0.5, 99.0)]
    for a, b in windows:
        want = collections.Counter(key(e["fields"]) for e in trace if e["msg"] == "HEARTBEAT" and a <= e["t"] < b)
        got = collections.Counter(key(m.to_dict()) for _, m in g.of("HEARTBEAT", a, b))
        assert got.most_common(1)[0][0] == want.most_common(1)[0][0], (a, b)


def test_replay_command_acks_match(replay):
    trace, g, _ = replay
    def key(f):
        return (f["command"], f["result"], f["target_system"], f["target_component"])
    assert [key(m.to_dict()) for _, m in g.of("COMMAND_ACK")] == \
        [key(e["fields"]) for e in trace if e["msg"] == "COMMAND_ACK"]


def test_replay_skid_mixing_ramp_and_override_timeout(replay):
    trace, g, t = replay
    want = servo_series((e["t"], e["fields"]) for e in trace if e["msg"] == "SERVO_OUTPUT_RAW")
    got = servo_series((tt, m.to_dict()) for tt, m in g.of("SERVO_OUTPUT_RAW"))
    for a, b in ((t["t_thr"] + 1.0, t["t_steer"]), (t["t_steer"] + 1.0, t["t_end"])):
        pw, pg = plateau(want, a, b), plateau(got, a, b)
        assert abs(pw[0] - pg[0]) <= 2 and abs(pw[1] - pg[1]) <= 2, (pw, pg)
    level = plateau(want, t["t_thr"] + 1.0, t["t_steer"])[0]
    assert abs(ramp_time(want, t["t_thr"], level) - ramp_time(got, t["t_thr"], level)) <= 0.15
    back_w = next(tt for tt, a, b in want if tt > t["t_end"] and (a, b) == (1500, 1500))
    back_g = next(tt for tt, a, b in got if tt > t["t_end"] and (a, b) == (1500, 1500))
    assert abs(back_w - back_g) <= 0.2


def test_replay_stream_set_and_rates(replay):
    trace, g, _ = replay
    trace_kinds = {e["msg"] for e in trace}
    got_kinds = {m.get_type() for _, m in g.got}
    assert got_kinds <= trace_kinds
    assert {"SERVO_OUTPUT_RAW", "SYS_STATUS", "RC_CHANNELS", "BATTERY_STATUS", "ATTITUDE"} <= got_kinds
    for kind in ("SERVO_OUTPUT_RAW", "SYS_STATUS", "BATTERY_STATUS"):
        want = len([x for x in trace_times(trace, kind) if 10 <= x < 20]) / 10.0
        got = len(g.of(kind, 10, 20)) / 10.0
        assert got == pytest.approx(want, rel=0.15), kind
    texts = {m.text for _, m in g.of("STATUSTEXT")}
    assert {"ArduPilot Ready", "Throttle armed", "Throttle disarmed"} <= texts


# ---- sheet byte vectors (independent of pymavlink on the sending side) -------------------
ARM_V2 = hx("fd 20 00 00 01 ff be 4c 00 00 | 00 00 80 3f" + " 00" * 24 + " 90 01 01 01 | 70 04")
SET_SERVO5 = hx("fd 20 00 00 03 ff be 4c 00 00 | 00 00 a0 40 00 00 c8 44" + " 00" * 20 + " b7 00 01 01 | 93 37")
ACK_ARM = hx("fd 0a 00 00 08 01 01 4d 00 00 | 90 01 00 00 00 00 00 00 ff be | 12 d3")
ACK_SERVO_FAILED = hx("fd 0a 00 00 09 01 01 4d 00 00 | b7 00 04 00 00 00 00 00 ff be | b3 92")
RC_1600_1400 = hx("fd 12 00 00 04 ff be 46 00 00 | 40 06 ff ff 78 05" + " ff" * 10 + " 01 01 | 54 fd")


def booted(**kw):
    core = make_fake(EmptyWorld(), FakeBoardConfig(boot_time=0.0, **kw))
    core.poll(0.0)
    return core


def test_acks_are_byte_exact_with_the_sheet():
    core = booted()
    core.mav.seq = 8
    core.feed(ARM_V2, 0.1)
    assert ACK_ARM in core.poll(0.1) and core.armed
    servo1 = bytearray(SET_SERVO5)  # same command on output 1, a ThrottleLeft motor output
    core2 = booted()
    core2.mav.seq = 9  # the ACK goes first, then STATUSTEXT "Channel 1 is already in use"
    frame = mavlink.MAVLink(None, 255, 190)
    frame.seq = 3
    pkt = frame.command_long_encode(1, 1, 183, 0, 1, 1600, 0, 0, 0, 0, 0).pack(frame)
    core2.feed(pkt, 0.1)
    out = core2.poll(0.1)
    assert ACK_SERVO_FAILED in out
    core3 = booted(frame="servo")
    core3.feed(bytes(servo1), 0.1)  # output 5 has no function: accepted, and it persists
    core3.poll(0.1)
    assert core3.outputs[4] == 1600 and core3.commands[-1][1:] == (183, (5.0, 1600.0, 0, 0, 0, 0, 0), 0)
    core3.poll(30.0)
    assert core3.outputs[4] == 1600  # DO_SET_SERVO has no timeout on the board


def test_overrides_only_from_the_gcs_id_with_keep_release_and_timeout():
    core = booted(frame="passthrough")
    core.feed(RC_1600_1400, 1.0)
    core.poll(1.0)
    assert core.outputs[0] == 1600 and core.outputs[2] == 1400
    g = Gcs(core)
    g.now = 2.0
    g.mav.rc_channels_override_send(1, 1, 65535, 65535, 1700, 65535, 65535, 65535, 65535, 65535)
    core.poll(2.0)
    assert core.outputs[0] == 1600 and core.outputs[2] == 1700  # 65535 kept channel 1 (timer not refreshed)
    core.poll(1.0 + 3.0)
    assert core.outputs[0] == 1500 and core.outputs[2] == 1700  # channel 1 timed out 3 s after its last value
    g.now = 4.5
    g.mav.rc_channels_override_send(1, 1, 65535, 65535, 0, 65535, 65535, 65535, 65535, 65535)
    core.poll(4.5)
    assert core.outputs[2] == 1500  # 0 released it to the (neutral) receiver
    other = Gcs(core, sysid=42)
    other.now = 5.0
    other.mav.rc_channels_override_send(1, 1, 1900, 65535, 1900, 65535, 65535, 65535, 65535, 65535)
    core.poll(5.0)
    assert core.outputs[0] == 1500 and core.ignored_overrides == 1


def test_skid_outputs_move_only_when_armed_in_a_pilot_mode():
    core = booted()
    g = Gcs(core)
    g.now = 0.1
    g.mav.rc_channels_override_send(1, 1, 1500, 65535, 1800, 65535, 65535, 65535, 65535, 65535)
    run_until(g, 1.5)
    assert core.outputs[0] == 1500  # disarmed: trim
    g.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    g.mav.rc_channels_override_send(1, 1, 1500, 65535, 1800, 65535, 65535, 65535, 65535, 65535)
    run_until(g, 2.5)
    assert core.outputs[0] == core.outputs[2] > 1700 and core.world.body.cmd_v > 0.3
    g.mav.command_long_send(1, 1, 176, 0, 1, 4, 0, 0, 0, 0, 0)  # HOLD
    run_until(g, 2.6)
    assert core.outputs[0] == 1500 and core.mode == 4


def test_what_ground_stations_send_besides():
    core = booted()
    g = Gcs(core)
    g.now = 0.1
    g.mav.param_request_list_send(1, 1)
    g.mav.file_transfer_protocol_send(0, 1, 1, bytes(251))  # MAVProxy/QGC probe FTP: ignored
    g.mav.command_long_send(1, 1, 187, 0, 0.5, 0.5, 0, 0, 0, 0, 0)  # DO_SET_ACTUATOR
    g.mav.command_long_send(1, 1, 520, 0, 1, 0, 0, 0, 0, 0, 0)  # REQUEST_AUTOPILOT_CAPABILITIES
    g.mav.command_long_send(1, 1, 511, 0, 132, 200000, 0, 0, 0, 0, 0)  # DISTANCE_SENSOR at 5 Hz
    g.mav.command_long_send(1, 1, 512, 0, 36, 0, 0, 0, 0, 0, 0)  # one SERVO_OUTPUT_RAW
    g.mav.command_long_send(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)  # for another vehicle: silent
    g.write(b"\x00\x01line noise\x02")
    g.mav.set_mode_send(1, 1, 15)  # legacy SET_MODE to GUIDED
    run_until(g, 2.0)
    params = {m.param_id: m.param_value for _, m in g.of("PARAM_VALUE")}
    assert params["SERVO1_FUNCTION"] == 73 and params["SERVO3_FUNCTION"] == 74 and params["MAV_GCS_SYSID"] == 255 and params["MAV_SYSID"] == 1
    assert {m.param_count for _, m in g.of("PARAM_VALUE")} == {len(params)}
    acks = [(m.command, m.result) for _, m in g.of("COMMAND_ACK")]
    assert acks == [(187, 3), (520, 3), (511, 0), (512, 0), (11, 0)]
    assert len(g.of("SERVO_OUTPUT_RAW")) == 1 and not core.armed and core.mode == 15
    assert core.bad_frames >= 1 and len(g.of("HEARTBEAT")) == 2


def test_signed_board_takes_only_correctly_signed_commands():
    key = secret_to_key("bench")
    core = booted(signing_key=key)
    Gcs(core).mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    wrong = Gcs(core, key=secret_to_key("other"))
    wrong.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    assert not core.armed and core.rejected == 2 and not core.commands
    good = Gcs(core, key=key)
    good.now = 0.2
    good.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    good.step(0.2)
    assert core.armed and good.of("COMMAND_ACK")[0][1].result == 0
    assert all(pkt[2] & 1 for pkt in core.poll(1.5))  # everything it sends is signed


def test_gcs_failsafe_holds_and_clears_overrides():
    core = booted(gcs_failsafe=True)
    g = Gcs(core)
    g.now = 0.1
    g.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    g.mav.rc_channels_override_send(1, 1, 1500, 65535, 1800, 65535, 65535, 65535, 65535, 65535)
    run_until(g, 6.0)
    assert core.mode == 0
    run_until(g, 7.0)
    assert core.mode == 4 and core.failsafe and not core.overrides.values
    assert "GCS Failsafe" in {m.text for _, m in g.of("STATUSTEXT")}


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=400), st.lists(st.integers(1, 40), max_size=20))
def test_any_bytes_never_break_the_board(data, cuts):
    core = booted()
    pos = 0
    for n in cuts + [len(data)]:
        core.feed(data[pos:pos + n], 0.1)
        pos += n
    core.poll(0.1)
    core.feed(bytes(300), 0.2)  # line noise ends: any half-read bogus header completes and fails
    core.mav.seq = 8
    core.feed(ARM_V2, 0.3)
    assert ACK_ARM in core.poll(0.3) and core.armed


def test_command_int_gets_a_command_ack_like_command_long():
    core = booted()
    frame = mavlink.MAVLink(None, 255, 190)
    pkt = frame.command_int_encode(1, 1, 0, 400, 0, 0, 1, 0, 0, 0, 0, 0, 0).pack(frame)  # arm
    core.feed(pkt, 0.1)
    acks = [m for m in mavlink.MAVLink(None).parse_buffer(b"".join(core.poll(0.1))) or []
            if m.get_type() == "COMMAND_ACK"]
    assert [(a.command, a.result) for a in acks] == [(400, 0)] and core.armed
    pkt = frame.command_int_encode(1, 1, 0, 31000, 0, 0, 0, 0, 0, 0, 0, 0, 0).pack(frame)  # not a Rover command
    core.feed(pkt, 0.2)
    acks = [m for m in mavlink.MAVLink(None).parse_buffer(b"".join(core.poll(0.2))) or []
            if m.get_type() == "COMMAND_ACK"]
    assert [(a.command, a.result) for a in acks] == [(31000, mavlink.MAV_RESULT_UNSUPPORTED)]
