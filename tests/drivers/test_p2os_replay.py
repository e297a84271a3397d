"""Replays of real AMRISim sessions (robot-to-client side) through the driver's parser, state and handshake."""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest

from core.clock import SimClock
from drivers.p2os.codec import SIP_TYPES, Parser, decode_config, decode_sip, decode_sync2
from drivers.p2os.config import P2OSConfig
from drivers.p2os.driver import P2OS
from drivers.p2os.models import model_for
from drivers.p2os.state import StateTracker
from drivers.pty_pair import PtyPair
from drivers.runner import lockstep
from fakes.runner import LockstepLink

TRACES = Path(__file__).resolve().parents[1] / "data" / "traces" / "p2os"  # copies of ../shared/data/traces
ALL = sorted(p.name for p in TRACES.glob("*.txt"))


def load(name: str) -> list[tuple[float, str, bytes]]:
    out = []
    for line in (TRACES / name).read_text().splitlines():
        parts = line.split()
        if len(parts) >= 3:
            out.append((float(parts[0]), parts[1], bytes.fromhex("".join(parts[2:]))))
    return out


@pytest.mark.parametrize("trace", ALL)
def test_every_recorded_packet_is_framed_under_random_chunking(trace: str) -> None:
    recorded = [d for _, direction, d in load(trace) if direction == "S>C"]
    stream = b"".join(recorded)
    rng = random.Random(trace)
    parser, got, i = Parser(), [], 0
    while i < len(stream):
        n = rng.randint(1, 64)
        got += parser.feed(stream[i:i + n])
        i += n
    assert len(got) == len(recorded) and parser.skipped == 0 and parser.bad_checksums == 0
    assert decode_sync2(got[2]) == ("AMRISim", "Pioneer", "p3dx")


def test_recorded_config_packet() -> None:
    (cfg,) = [decode_config(p) for p in Parser().feed(b"".join(d for _, s, d in load(ALL[0]) if s == "S>C"))
              if p.type == 0x20]
    assert (cfg["robot_class"], cfg["subclass"], cfg["serial"], cfg["name"]) == ("Pioneer", "p3dx", "SIM", "AMRISim")
    assert cfg["watchdog"] == 2000 and cfg["sip_cycle"] == 100 and cfg["autobaud"] == 2
    assert cfg["firmware"] == "S.0"


@pytest.mark.parametrize("trace", ["aria-simplemotion-vs-amrisim.txt", "player-p2os-vs-amrisim.txt"])
def test_odometry_agrees_with_reported_velocities(trace: str) -> None:
    """p3dx DistConvFactor 0.485 turns AMRISim's counters into the distance its wheel speeds imply."""
    tr = StateTracker(model_for("p3dx"))
    path = dist_v = turn_w = 0.0
    last = None
    for t, direction, data in load(trace):
        if direction != "S>C":
            continue
        for p in Parser().feed(data):
            if p.type not in SIP_TYPES:
                continue
            st = tr.update(decode_sip(p), t)
            if last is not None:
                dt = t - last[0]
                path += st.pose.distance_to(last[1].pose)
                dist_v += abs(st.v) * dt
                turn_w += st.w * dt
            last = (t, st)
    final = last[1]
    assert path > 0.5
    assert path == pytest.approx(dist_v, rel=0.1)
    assert final.pose.theta == pytest.approx(math.remainder(turn_w, 2 * math.pi), abs=0.03)
    assert final.battery_voltage == pytest.approx(13.0)
    assert len(final.ranges) in (0, 16)


class RecordedRobot:
    """Answers the driver with the recorded robot side: sync replies on cue, then the stream at its times."""

    def __init__(self, trace: str) -> None:
        self.replies = [(t, d) for t, s, d in load(trace) if s == "S>C"]
        self.parser = Parser()
        self.step = 0  # sync replies given
        self.opened_at: float | None = None
        self.t_open = self.replies[3][0]
        self.i = 3
        self._pending: list[bytes] = []

    def feed(self, data: bytes, now: float) -> None:
        for p in self.parser.feed(data):
            if self.step < 3 and p.type == self.step:
                self.step += 1
                self._pending = [self.replies[self.step - 1][1]]
            elif self.step == 3 and p.type == 1 and self.opened_at is None:
                self.opened_at = now

    def poll(self, now: float) -> list[bytes]:
        out, self._pending = self._pending, []
        if self.opened_at is not None:
            while self.i < len(self.replies) and self.replies[self.i][0] - self.t_open <= now - self.opened_at:
                out.append(self.replies[self.i][1])
                self.i += 1
        return out


def test_driver_connects_to_recorded_amrisim_session() -> None:
    clock, pair = SimClock(), PtyPair()
    link = LockstepLink(RecordedRobot("aria-simpleconnect-vs-amrisim.txt"), pair)
    port = pair.open_driver_port()

    def pump() -> None:
        clock.advance(0.01)
        pair.settle()
        link.poll(clock.now())
        pair.settle()

    drv = P2OS(P2OSConfig(port="unused"), clock, port=port, runner=lockstep(pump))
    try:
        drv.open()
        ident = drv.identity()
        assert (ident["name"], ident["class"], ident["subclass"], ident["firmware"]) == (
            "AMRISim", "Pioneer", "p3dx", "S.0")
        assert drv.model.subclass == "p3dx"
        for _ in range(100):
            pump()
            drv.poll(clock.now())
        st = drv.state()
        assert st.battery_voltage == pytest.approx(13.0)
        assert len(st.ranges) == 16 and all(r.distance is None for r in st.ranges)  # 5000 mm: no echo
        assert st.timestamp > 0.9
    finally:
        drv.close()
        port.close()
        pair.close()
