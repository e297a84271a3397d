"""The sans-I/O Kobuki session on bytes and times alone: the fake firmware's packets in, its parser reads ours."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.kobuki.feedback import Feedback
from drivers.kobuki.session import CommandTimeout, KobukiSession, LinkBack, LinkLost, Resync
from fakes.kinematics import EmptyWorld
from fakes.kobuki.firmware import make_fake
from tests_kobuki_vectors import SHEET_BASIC_ONLY, SHEET_FULL


class Bench:
    """A session and the fake firmware wired together by hand, 10 ms per step, no port at all."""

    def __init__(self, **timing) -> None:
        self.s = KobukiSession(**timing)
        self.fake = make_fake(EmptyWorld())
        self.now = 0.0
        self.events: list[object] = []
        self.quiet = False  # the fake's packets are thrown away (frozen stream)

    def step(self, dt: float = 0.01) -> None:
        self.now = round(self.now + dt, 9)
        packets = self.fake.poll(self.now)
        self.events += self.s.feed(b"" if self.quiet else b"".join(packets), self.now)
        self.fake.feed(self.s.poll(self.now), self.now)

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / 0.01)):
            self.step()

    def sent(self, name: str, since: float = -1.0) -> list:
        return [r for r in self.fake.received if r.name == name and r.t >= since]

    def of(self, cls):
        return [e for e in self.events if isinstance(e, cls)]


def test_says_nothing_before_the_base_has_spoken():
    s = KobukiSession()
    assert s.poll(0.0) == b"" and s.poll(5.0) == b""
    assert s.next_deadline is None
    assert s.drive(200, 0, 5.0)  # bytes, but a stop: the link is not alive
    assert s.command == (0, 0)


def test_sheet_packets_decode_to_feedback_events():
    s = KobukiSession()
    ev = s.feed(SHEET_FULL + SHEET_BASIC_ONLY, 1.0)
    fbs = [e for e in ev if isinstance(e, Feedback)]
    assert len(fbs) == 2 and all(fb.core is not None for fb in fbs)
    assert s.alive and s.packets == 2 and s.last_packet == 1.0


def test_identity_asked_on_each_packet_until_answered_then_never_again():
    b = Bench()
    b.s.request_identity(0.0)
    b.run(0.5)
    asks = b.sent("request_extra")
    assert asks and asks[0].fields.get("flags", 0x0B) == 0x0B
    assert b.s.identified and b.s.have_gains
    n = len(asks)
    b.run(1.0)
    assert len(b.sent("request_extra")) == n


def test_refresh_keeps_the_command_going_at_the_interval():
    b = Bench(refresh_interval=0.1, command_timeout=10.0)
    b.run(0.1)
    b.fake.feed(b.s.drive(300, 0, b.now), b.now)
    t0 = b.now
    b.run(1.0)
    times = [r.t for r in b.sent("base_control", t0)]
    assert all(r.fields == {"speed": 300, "radius": 0} for r in b.sent("base_control", t0))
    gaps = [y - x for x, y in zip(times, times[1:])]
    assert max(gaps) <= 0.1 + 0.01 + 1e-9 and len(times) >= 10
    assert b.s.next_deadline == pytest.approx(times[-1] + 0.1)


def test_command_timeout_sends_a_stop():
    b = Bench(command_timeout=0.3)
    b.run(0.1)
    b.fake.feed(b.s.drive(200, 0, b.now), b.now)
    t_cmd = b.now
    assert b.s.next_deadline <= t_cmd + 0.3
    b.run(0.5)
    stops = [r for r in b.sent("base_control", t_cmd + 0.3) if r.fields["speed"] == 0]
    assert stops and stops[0].t <= t_cmd + 0.3 + 0.011
    assert [e.idle for e in b.of(CommandTimeout)] == [pytest.approx(0.3 + 0.01, abs=0.011)]
    assert not b.s.moving


def test_frozen_stream_is_a_lost_link_then_every_command_is_a_stop_until_it_is_back():
    b = Bench(feedback_timeout=0.2, command_timeout=10.0)
    b.s.request_identity(0.0)
    b.run(0.5)
    b.fake.feed(b.s.drive(300, 0, b.now), b.now)
    b.quiet = True
    t_quiet = b.now
    b.run(0.4)
    assert not b.s.alive
    lost = b.of(LinkLost)
    assert len(lost) == 1 and 0.2 < lost[0].silent <= 0.2 + 0.011
    assert b.sent("base_control", lost[0].timestamp)[0].fields == {"speed": 0, "radius": 0}
    b.fake.feed(b.s.drive(300, 0, b.now), b.now)  # never move blind
    assert b.sent("base_control")[-1].fields == {"speed": 0, "radius": 0}
    b.quiet = False
    t_back = b.now
    b.run(0.1)
    assert b.s.alive and len(b.of(LinkBack)) == 1 and b.of(LinkBack)[0].gap > 0.4
    assert b.sent("request_extra", t_back)  # the base that came back may be another one
    assert t_quiet < lost[0].timestamp


def test_garbage_is_reported_as_resync_and_skipped():
    s = KobukiSession()
    ev = s.feed(b"\x01\x02\x03" + SHEET_BASIC_ONLY, 0.0)
    assert [type(e) for e in ev] == [Resync, Feedback] and ev[0].dropped == 3


def test_restart_forgets_the_command_and_asks_the_identity_again():
    b = Bench()
    b.s.request_identity(0.0)
    b.run(0.3)
    b.fake.feed(b.s.drive(100, 0, b.now), b.now)
    b.s.restart(b.now)
    assert b.s.command == (0, 0) and not b.s.alive and b.s.reask
    t = b.now
    b.run(0.1)
    assert b.sent("request_extra", t) and b.sent("base_control", t)[-1].fields["speed"] == 0


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(min_value=1, max_value=40), min_size=1, max_size=30),
       junk=st.lists(st.binary(max_size=12).map(lambda b: b.replace(b"\xaa", b"\x00")), min_size=3, max_size=3))
def test_any_chunking_with_garbage_between_packets_yields_every_packet(cuts, junk):
    stream = junk[0] + SHEET_FULL + junk[1] + SHEET_BASIC_ONLY + junk[2] + SHEET_FULL
    s = KobukiSession()
    events, i, k = [], 0, 0
    while i < len(stream):
        n = cuts[k % len(cuts)]
        events += s.feed(stream[i:i + n], 0.001 * k)
        i, k = i + n, k + 1
    assert sum(isinstance(e, Feedback) for e in events) == 3
    assert sum(e.dropped for e in events if isinstance(e, Resync)) == sum(len(j) for j in junk)
