"""The fake Pioneer firmware, driven with bytes from the protocol sheet and the recorded client traces."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.p2os.firmware import FakeP2OSConfig, PioneerFirmware, make_fake
from fakes.p2os.wire import Deframer, pack, sum16

H = bytes.fromhex
TRACES = Path(__file__).resolve().parents[1] / "data" / "traces" / "p2os"  # copies of ../shared/data/traces

SYNC0, SYNC1, SYNC2 = H("FA FB 03 00 00 00"), H("FA FB 03 01 00 01"), H("FA FB 03 02 00 02")
OPEN, CLOSE, PULSE = SYNC1, SYNC2, SYNC0
ENABLE1 = H("FA FB 06 04 3B 01 00 05 3B")


def cmd(num: int, value: int | None = None) -> bytes:
    """Test-side encoder, from the sheet's section 2.5 (sign-magnitude ints)."""
    body = bytes([num]) if value is None else bytes([num, 0x3B if value >= 0 else 0x1B]) + struct.pack(
        "<H", abs(value))
    return pack(body)


class Bench:
    """The firmware on an empty floor, stepped at `dt`; collects every packet it sends."""

    def __init__(self, cfg: FakeP2OSConfig | None = None, dt: float = 0.01) -> None:
        self.world = EmptyWorld(DiffDriveBody(wheel_base=0.357, max_accel=2.0, max_angular_accel=8.0))
        self.fw: PioneerFirmware = make_fake(self.world, cfg)
        self.t = 0.0
        self.dt = dt
        self.sent: list[tuple[float, bytes]] = []
        self.frames = Deframer()

    def send(self, data: bytes) -> list[bytes]:
        self.fw.feed(data, self.t)
        return self.step()

    def step(self) -> list[bytes]:
        self.t += self.dt
        self.world.step(self.dt)
        out = self.fw.poll(self.t)
        self.sent += [(self.t, p) for p in out]
        return out

    def run(self, seconds: float, keepalive: bytes | None = PULSE) -> None:
        n = int(round(seconds / self.dt))
        for k in range(n):
            if keepalive is not None and k % 25 == 0:
                self.fw.feed(keepalive, self.t)
            self.step()

    def connect(self) -> None:
        assert self.send(SYNC0) == [SYNC0]
        assert self.send(SYNC1) == [SYNC1]
        self.send(SYNC2)
        self.send(OPEN)
        self.send(ENABLE1)

    def sips(self) -> list[bytes]:
        return [p for _, p in self.sent if p[3] in (0x32, 0x33)]

    def last_sip(self) -> dict:
        p = self.sips()[-1]
        x, y, th, lv, rv, bat, sb, ctl, flags, comp, n = struct.unpack_from("<HHhhhBHhHBB", p, 4)
        return dict(x=x, y=y, th=th, lv=lv, rv=rv, bat=bat, stallbump=sb, flags=flags, n=n, raw=p)


def test_sheet_checksum_examples() -> None:
    assert sum16(H("04 3B 01 00")) == 0x053B
    assert sum16(H("0F 2B 04 0A 3C 0A 40")) == 0x4F7F
    assert pack(H("90 E8 03 00 00 18 FC FF FF")) == H("FA FB 0B 90 E8 03 00 00 18 FC FF FF 90 00")


def test_handshake_echoes_and_sync2_reply() -> None:
    b = Bench(FakeP2OSConfig(name="MyRobot", subclass="p3dx-sh"))
    assert b.send(SYNC0) == [SYNC0] and b.send(SYNC1) == [SYNC1]
    (reply,) = b.send(SYNC2)
    assert reply == H("FA FB 1B 02 4D 79 52 6F 62 6F 74 00 50 69 6F 6E 65 65 72 00 70 33 64 78 2D 73 68 00 B7 74")
    assert b.send(H("FA FB 06 0B 3B 2C 01 37 3C")) == []  # not open yet: commands ignored
    b.send(OPEN)
    assert b.fw.phase == "open"


def test_out_of_order_sync_restarts_and_bad_checksum_is_dropped() -> None:
    b = Bench()
    assert b.send(SYNC1) == []  # SYNC1 before SYNC0
    assert b.send(H("FA FB 03 00 00 01")) == []  # SYNC0 with a bad checksum
    assert b.fw.deframer.bad == 1
    assert b.send(b"\xfa\xfa" + SYNC0) == [SYNC0]  # FA FA FB still finds the header


def test_sip_every_100ms_layout_and_motors_disabled_until_enable() -> None:
    b = Bench()
    for p in (SYNC0, SYNC1, SYNC2, OPEN):
        b.send(p)
    b.run(1.0)
    times = [t for t, p in b.sent if p[3] in (0x32, 0x33)]
    assert 10 <= len(times) <= 11
    assert all(abs((b2 - a) - 0.1) <= b.dt + 1e-9 for a, b2 in zip(times, times[1:]))  # on the step grid
    assert times[-1] - times[0] == pytest.approx(0.1 * (len(times) - 1), abs=b.dt)  # no drift
    s = b.last_sip()
    assert s["flags"] & 1 == 0 and s["flags"] & 0b110  # motors off, sonar arrays on
    assert len(s["raw"]) <= 200 and s["raw"][2] == len(s["raw"]) - 3
    assert s["bat"] == 126
    b.send(ENABLE1)
    b.run(0.2)
    assert b.last_sip()["flags"] & 1


def test_vel_and_rvel_ramp_with_seta_limits() -> None:
    b = Bench()
    b.connect()
    b.send(cmd(5, 500))  # SETA +500 mm/s^2
    b.send(cmd(11, 400))  # VEL 400
    b.run(0.4)
    assert b.world.body.v == pytest.approx(0.2, abs=0.02)  # half-way up the 500 mm/s^2 ramp
    b.run(1.0)
    assert b.world.body.v == pytest.approx(0.4)
    b.send(cmd(6, 250))  # SETV caps translation
    b.run(1.0)
    assert b.world.body.v == pytest.approx(0.25)
    b.send(cmd(21, -30))  # RVEL -30 deg/s
    b.run(1.0)
    assert b.world.body.w == pytest.approx(math.radians(-30))
    b.send(cmd(9, 20))  # ROTATE is RVEL
    b.run(1.0)
    assert b.world.body.w == pytest.approx(math.radians(20))
    b.send(cmd(29))  # STOP
    b.run(2.0)
    assert b.world.body.v == 0.0 and b.world.body.w == 0.0 and b.fw.motors_enabled


@pytest.mark.parametrize("vel2", [H("FA FB 06 20 3B 05 FB 26 36"), H("FA FB 06 20 1B FB 04 1B 1F")])
def test_vel2_either_sign_encoding_spins_left_wheel_back(vel2: bytes) -> None:
    b = Bench()
    b.connect()
    b.send(vel2)  # right +5, left -5 units of 20 mm/s
    b.run(1.0)
    left, right = b.world.body.wheel_speeds
    assert left == pytest.approx(-0.1, abs=0.005) and right == pytest.approx(0.1, abs=0.005)
    s = b.last_sip()
    assert s["lv"] < 0 < s["rv"]


def test_move_head_dhead_and_e_stop() -> None:
    b = Bench()
    b.connect()
    b.send(cmd(8, 500))  # MOVE 500 mm
    b.run(5.0)
    assert b.world.body.x == pytest.approx(0.5, abs=0.01) and b.world.body.v == 0.0
    b.send(cmd(12, 90))  # HEAD 90 deg
    b.run(4.0)
    assert b.world.body.theta == pytest.approx(math.pi / 2, abs=0.02)
    b.send(cmd(13, -45))  # DHEAD -45
    b.run(4.0)
    assert b.world.body.theta == pytest.approx(math.pi / 4, abs=0.02)
    b.send(cmd(11, 300))
    b.run(1.5)
    b.send(cmd(55))  # E_STOP overrides deceleration
    b.step()
    assert b.world.body.v == 0.0


def test_seto_sonar_config_encoder_and_unknown_commands() -> None:
    b = Bench()
    b.connect()
    b.send(cmd(11, 300))
    b.run(1.5)
    assert b.last_sip()["x"] > 0
    b.send(H("FA FB 04 07 3B 07 3B"))  # SETO as ROS p2os sends it: type byte, no value
    b.send(cmd(11, 0))
    b.run(1.0)
    assert b.last_sip()["x"] < 200
    b.send(cmd(28, 0))  # SONAR 0
    b.run(0.3)
    assert b.last_sip()["flags"] & 0b11110 == 0 and b.last_sip()["n"] == 0
    (config,) = [p for p in b.send(cmd(18, 1)) if p[3] == 0x20]
    assert config.split(b"\x00")[0][4:] == b"Pioneer"
    (enc,) = [p for p in b.send(cmd(19, 1)) if p[3] == 0x90]
    left, right = struct.unpack_from("<ii", enc, 4)
    assert left > 0 and right > 0
    b.send(H("FA FB 05 C8 01 02 C8 03"))  # command 200: unknown (checksum 0xC801 ^ 0x02)
    b.send(H("FA FB 06 0B 3B 2C 01 37 3C"))  # VEL 300 right after it still works
    b.run(1.5)
    assert b.world.body.v == pytest.approx(0.3)
    assert [r.name for r in b.fw.received if r.name != "PULSE"][-2:] == ["#200", "VEL"]


def test_watchdog_stops_and_next_packet_resumes() -> None:
    b = Bench()
    b.connect()
    b.send(cmd(11, 300))
    b.run(3.0, keepalive=None)
    assert b.fw.watchdog_tripped and b.world.body.v == 0.0
    b.send(PULSE)
    b.run(1.5, keepalive=PULSE)
    assert b.world.body.v == pytest.approx(0.3)


def test_position_counters_wrap_at_15_bits() -> None:
    b = Bench(FakeP2OSConfig(subclass="p3dx"))  # 0.485 mm per unit: wraps every 15.9 m
    b.connect()
    b.send(cmd(11, 1000))
    xs = []
    for _ in range(20):
        b.run(1.0)
        xs.append(b.last_sip()["x"])
    assert all(0 <= x < 0x8000 for x in xs)
    assert any(x2 < x1 for x1, x2 in zip(xs, xs[1:]))  # it wrapped


def test_close_returns_to_sync_and_disables_motors() -> None:
    b = Bench()
    b.connect()
    b.send(cmd(11, 300))
    b.run(0.5)
    b.send(CLOSE)
    n = len(b.sips())
    b.run(1.0)
    assert len(b.sips()) == n and b.fw.phase == "sync" and not b.fw.motors_enabled
    assert b.world.body.cmd_v == 0.0
    assert b.send(SYNC0) == [SYNC0]


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=200), st.lists(st.integers(1, 30), max_size=6))
def test_firmware_survives_any_bytes_and_keeps_sync(noise: bytes, cuts: list[int]) -> None:
    b = Bench()
    b.connect()
    pos = 0
    for c in cuts + [len(noise)]:
        b.send(noise[pos:pos + c])
        pos += c
    b.send(noise[pos:])
    b.send(b"\x00" * 260)  # outrun any false length byte the noise left open
    b.send(H("FA FB 06 0B 3B 2C 01 37 3C"))
    assert b.fw.received[-1].name == "VEL" and b.fw.received[-1].value == 300


# ---- replay of the recorded clients ------------------------------------------

def load_trace(name: str) -> list[tuple[float, str, bytes]]:
    out = []
    for line in (TRACES / name).read_text().splitlines():
        parts = line.split()
        if len(parts) >= 3:
            out.append((float(parts[0]), parts[1], bytes.fromhex("".join(parts[2:]))))
    return out


def replay_client(name: str) -> Bench:
    b = Bench(FakeP2OSConfig(subclass="p3dx"))
    for t, direction, data in load_trace(name):
        if direction != "C>S":
            continue
        while b.t + b.dt <= t:
            b.step()
        b.fw.feed(data, b.t)
    b.run(0.3, keepalive=None)
    return b


@pytest.mark.parametrize("trace", ["aria-simpleconnect-vs-amrisim.txt", "aria-simplemotion-vs-amrisim.txt",
                                   "player-p2os-vs-amrisim.txt"])
def test_recorded_clients_get_the_same_shape_of_answers(trace: str) -> None:
    recorded = [d for _, direction, d in load_trace(trace) if direction == "S>C"]
    b = replay_client(trace)
    ours = [p for _, p in b.sent]
    # the same handshake replies, in the same order
    assert [p[3] for p in ours[:3]] == [p[3] for p in recorded[:3]] == [0, 1, 2]
    assert ours[2].count(b"\x00") >= 3
    # SIPs: standard types, roughly the recorded count (10 per second of open session)
    rec_sips = [p for p in recorded if p[3] in (0x32, 0x33)]
    our_sips = [p for p in ours if p[3] in (0x32, 0x33)]
    assert abs(len(our_sips) - len(rec_sips)) <= max(3, len(rec_sips) // 10)
    # a CONFIG reply where the client asked for one
    assert any(p[3] == 0x20 for p in ours) == any(p[3] == 0x20 for p in recorded)
    assert b.fw.phase == "sync"  # every recorded client closed at the end


def test_player_vel2_stream_turns_left_and_aria_motion_moves_forward() -> None:
    b = replay_client("player-p2os-vs-amrisim.txt")
    vel2 = b.fw.commands("VEL2")
    assert vel2 and all(r.value == 0x080B for r in vel2)  # left 8, right 11 units
    assert b.world.body.theta > 0.1 and b.world.body.x > 0.2
    a = replay_client("aria-simplemotion-vs-amrisim.txt")
    assert a.fw.commands("VEL") and a.world.body.x ** 2 + a.world.body.y ** 2 > 0.1


def test_make_fake_from_the_robots_base_section() -> None:
    from drivers.p2os.config import P2OSConfig  # the assembly hands the driver's config section in

    fw = make_fake(EmptyWorld(), P2OSConfig(port="/dev/ttyUSB0", model="p3at", baud=19200))
    assert fw.robot.subclass == "p3at" and fw.baud == 19200
    assert make_fake(EmptyWorld(), P2OSConfig(port="x")).robot.subclass == "p3dx-sh"
