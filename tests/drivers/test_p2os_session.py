"""The P2OS session alone, sans I/O: bytes and time in, events and bytes out, against the fake firmware core.

No port, no thread, no runner: the session is fed what the fake sends and
the fake is fed what `poll()` returns, on a clock this test moves.
"""

from __future__ import annotations

import dataclasses

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import DeviceTimeout
from drivers.p2os.config import P2OSConfig
from drivers.p2os.session import Connected, Lost, P2OSSession, Ready, RobotConfig, SipReceived, Stale
from fakes.p2os.firmware import make_fake
from p2os_rig import p3dx_world

DT = 0.01


class Loop:
    """A session wired straight to the fake's core."""

    def __init__(self, **overrides) -> None:
        self.cfg = dataclasses.replace(P2OSConfig(port="fake"), **overrides)
        self.world = p3dx_world()
        self.core = make_fake(self.world)
        self.session = P2OSSession(self.cfg, name="p2os", url="fake", serial=False)
        self.t = 0.0
        self.events: list = []
        self.heard = True  # False: the fake's bytes are lost (a frozen controller)
        self.sent: list[tuple[float, bytes]] = []

    def step(self) -> list:
        self.t = round(self.t + DT, 9)
        self.world.step(DT)
        data = b"".join(self.core.poll(self.t)) if self.heard else b""
        ev = self.session.feed(data, self.t)
        out = self.session.poll(self.t)
        if out:
            self.sent.append((self.t, out))
            self.core.feed(out, self.t)
        self.events += ev
        return ev

    def run(self, seconds: float) -> None:
        for _ in range(round(seconds / DT)):
            self.step()

    def open(self) -> None:
        for _ in range(300):
            self.step()
            if self.session.is_open:
                return
        raise AssertionError("the session did not open")


def test_handshake_and_set_up_need_no_port():
    lp = Loop()
    lp.open()
    kinds = [type(e) for e in lp.events]
    assert kinds.index(Connected) < kinds.index(RobotConfig) < kinds.index(Ready)
    conn = next(e for e in lp.events if isinstance(e, Connected))
    assert conn.identity["subclass"] == "p3dx-sh" and conn.baud is None  # TCP-like: no rate to find
    names = [r.name for r in lp.core.received]
    assert names[:4] == ["SYNC0", "SYNC1", "SYNC2", "OPEN"] and "ENABLE" in names
    assert lp.core.motors_enabled and lp.t < 0.5


def test_the_keepalive_is_due_by_next_deadline_and_not_before():
    lp = Loop()
    lp.open()
    lp.run(0.2)
    last = lp.sent[-1][0]
    due = lp.session.next_deadline
    assert due is not None and due <= last + lp.cfg.pulse_interval + 1e-9
    while lp.t + DT < last + lp.cfg.pulse_interval - 1e-9:
        lp.step()
        assert lp.sent[-1][0] == last  # nothing goes out before it is due
    lp.run(2 * DT)
    assert lp.sent[-1][0] > last and lp.core.received[-1].name == "PULSE"


def test_moving_resends_the_command_and_silence_stops_then_loses_the_base():
    lp = Loop(stale_after=0.5, lost_after=1.5, command_timeout=0.0)
    lp.open()
    data = lp.session.command(300, 0, lp.t)
    lp.core.feed(data, lp.t)
    lp.run(1.2)
    assert lp.world.body.v > 0.2
    assert [r.value for r in lp.core.commands("VEL")].count(300) >= 2  # re-sent as the keep-alive
    lp.heard = False  # the controller freezes
    t0 = lp.t
    while not any(isinstance(e, Stale) for e in lp.step()):
        assert lp.t < t0 + 1.0
    assert lp.t - t0 <= 0.5 + 0.1 + DT  # a SIP every 100 ms: stale within stale_after of the last one
    assert lp.core.commands("VEL")[-1].value == 0
    assert lp.session.command(300, 0, lp.t) == lp.session._encode_motion(0, 0)  # never drive blind
    while not (lost := [e for e in lp.step() if isinstance(e, Lost)]):
        assert lp.t < t0 + 3.0
    assert isinstance(lost[0].error, DeviceTimeout) and "no SIP from fake" in str(lost[0].error)
    assert lost[0].retry_at is None and lp.session.lost and lp.session.next_deadline is None
    assert lp.session.command(300, 0, lp.t) == b""  # lost: nothing to command


def test_command_timeout_stops_a_caller_that_went_quiet():
    lp = Loop(command_timeout=0.5)
    lp.open()
    lp.core.feed(lp.session.command(200, 10, lp.t), lp.t)
    lp.run(0.4)
    assert lp.session.moving
    lp.run(0.2)
    assert not lp.session.moving and lp.core.commands("VEL")[-1].value == 0


def _sip_frames() -> list[bytes]:
    """Real SIP frames from the fake, captured once the session is open."""
    lp = Loop()
    lp.open()
    frames: list[bytes] = []
    for _ in range(60):
        lp.t = round(lp.t + DT, 9)
        lp.world.body.command(0.2, 0.1)
        lp.world.step(DT)
        frames += lp.core.poll(lp.t)
    return frames


FRAMES = _sip_frames()


def _open_session() -> P2OSSession:
    lp = Loop()
    lp.open()
    return lp.session


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(picks=st.lists(st.integers(0, len(FRAMES) - 1), min_size=1, max_size=8),
       noise=st.lists(st.binary(max_size=40), min_size=9, max_size=9),
       cuts=st.lists(st.integers(1, 64), min_size=1, max_size=30))
def test_any_garbage_and_any_chunking_never_raise_and_every_sip_gets_through(picks, noise, cuts):
    s = _open_session()
    stream = b"".join(noise[i] + FRAMES[p] for i, p in enumerate(picks)) + noise[-1] + bytes(260)
    got: list = []
    t, i, k = s.last_sip, 0, 0
    while i < len(stream):
        n = cuts[k % len(cuts)]
        t += 0.001
        got += [e.sip for e in s.feed(stream[i:i + n], t) if isinstance(e, SipReceived)]
        s.poll(t)
        i, k = i + n, k + 1
    want = [s_ for s_ in (_decode(FRAMES[p]) for p in picks)]
    it = iter(got)
    assert all(any(g == w for g in it) for w in want), "a SIP embedded in noise was lost"


def _decode(frame: bytes):
    s = _open_session()
    (ev,) = [e for e in s.feed(frame, s.last_sip + 0.001) if isinstance(e, SipReceived)]
    return ev.sip
