"""The sans-I/O MAVLink PWM session on bytes and times alone, against the fake board's firmware core."""

from __future__ import annotations

import logging
import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.errors import DeviceError, DeviceTimeout
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.session import BoardBack, BoardLost, Failed, MavlinkPwmSession, Ready
from fakes.kinematics import EmptyWorld
from fakes.mavlink_pwm.firmware import FakeBoardConfig, make_fake


class Bench:
    """A session and the fake board wired by hand, `dt` s per step, no port at all."""

    def __init__(self, board: FakeBoardConfig | None = None, dt: float = 0.01, **cfg) -> None:
        self.config = dataclasses.replace(MavlinkPwmConfig(port="(bench)"), **cfg)
        self.s = MavlinkPwmSession(self.config)
        self.board = make_fake(EmptyWorld(), board or FakeBoardConfig())
        self.dt = dt
        self.now = 0.0
        self.events: list[object] = []
        self.quiet = False  # the board runs on but none of its bytes arrive
        self.wire = bytearray()  # everything the board sent, in order

    def step(self) -> None:
        self.now = round(self.now + self.dt, 9)
        data = b"".join(self.board.poll(self.now))
        self.wire += data
        self.events += self.s.feed(b"" if self.quiet else data, self.now)
        self.board.feed(self.s.poll(self.now), self.now)

    def run(self, seconds: float, until=None) -> None:
        for _ in range(round(seconds / self.dt)):
            self.step()
            if until is not None and until():
                return

    def of(self, cls):
        return [e for e in self.events if isinstance(e, cls)]

    def received(self, kind: str, since: float = -1.0):
        return [(t, f) for t, k, f in self.board.received if k == kind and t >= since]


def test_handshake_sets_the_mode_arms_and_asks_for_streams():
    b = Bench(FakeBoardConfig(initial_mode=4))  # the board boots in HOLD
    b.s.start(0.0)
    b.run(10.0, until=lambda: b.s.done)
    assert b.s.ready and b.s.error is None and len(b.of(Ready)) == 1
    cmds = [c for _, c, _, _ in b.board.commands]
    assert cmds.count(511) >= 5 and cmds.index(176) < cmds.index(400)
    assert all(res == 0 for *_, res in b.board.commands)
    assert b.board.armed and b.s.status.armed and b.s.status.custom_mode == 0
    assert b.of(Ready)[0].timestamp >= 0.35  # not before the board left INITIALISING


def test_silent_board_fails_the_handshake_after_connect_timeout_with_a_hint():
    s = MavlinkPwmSession(MavlinkPwmConfig(port="/dev/ttyACM9", connect_timeout=1.5))
    s.start(0.0)
    assert s.poll(0.0)  # our first heartbeat
    assert s.next_deadline <= 1.0  # the next heartbeat, before the handshake's own deadline
    t, events = 0.0, []
    while not s.done:
        t = s.next_deadline
        s.poll(t)
        events += s.feed(b"", t)
    assert t == pytest.approx(1.5)
    assert isinstance(s.error, DeviceTimeout) and "nothing arrived" in str(s.error) and "/dev/ttyACM9" in str(s.error)
    assert [type(e) for e in events] == [Failed]


def test_another_system_on_the_link_is_named_in_the_failure():
    b = Bench(FakeBoardConfig(sysid=2), connect_timeout=1.0)
    b.s.start(0.0)
    b.run(2.0, until=lambda: b.s.done)
    assert "heard only system 2 component 1" in str(b.s.error) and "target_system" in str(b.s.error)
    assert not any(hasattr(e, "get_type") for e in b.events)  # none of its messages count


def test_keep_alive_heartbeat_and_pulse_refresh():
    b = Bench()
    b.s.start(0.0)
    b.run(5.0, until=lambda: b.s.ready)
    t0 = b.now
    b.board.feed(b.s.set_pulses({3: 1700, 1: 1500}, b.now), b.now)
    b.run(3.0)
    hbs = [t for t, _ in b.received("HEARTBEAT", t0)]
    ovs = b.received("RC_CHANNELS_OVERRIDE", t0 + b.dt / 2)  # after the neutral the handshake ended with
    assert max(y - x for x, y in zip(hbs, hbs[1:])) <= 1.0 + b.dt + 1e-9
    assert max(y[0] - x[0] for x, y in zip(ovs, ovs[1:])) <= 0.1 + b.dt + 1e-9
    assert all(f["chan3_raw"] == 1700 for _, f in ovs)
    assert b.board.outputs[0] == b.board.outputs[2] > 1500


def test_lost_heartbeat_goes_neutral_holds_it_and_rearms_when_back(caplog):
    caplog.set_level(logging.INFO, logger="drivers.mavlink_pwm")
    b = Bench(heartbeat_timeout=1.0)
    b.s.start(0.0)
    b.run(5.0, until=lambda: b.s.ready)
    b.board.feed(b.s.set_pulses({3: 1700, 1: 1500}, b.now), b.now)
    b.run(0.5)
    b.quiet = True
    t_quiet = b.now
    b.run(1.5)
    lost = b.of(BoardLost)
    assert len(lost) == 1 and lost[0].timestamp - t_quiet <= 1.0 + 0.02 + 1e-9
    after = b.received("RC_CHANNELS_OVERRIDE", lost[0].timestamp)
    assert after and all(f["chan3_raw"] == 1500 for _, f in after)
    assert b.s.set_pulses({3: 1800, 1: 1500}, b.now) == b""  # held at neutral
    b.board.armed = False  # say the board rebooted meanwhile
    b.quiet = False
    b.run(1.0)
    assert len(b.of(BoardBack)) == 1 and not b.s.lost
    assert all(f["chan3_raw"] == 1500 for _, f in b.received("RC_CHANNELS_OVERRIDE", t_quiet + 1.0))
    assert b.board.armed  # armed again by the session
    assert b.s.set_pulses({3: 1800, 1: 1500}, b.now) != b""
    # the loop reports a silent base once (SafetyStop); the session's side of it is INFO, loss and return
    said = [r for r in caplog.records if "heartbeat" in r.getMessage() or "is back" in r.getMessage()]
    assert len(said) >= 3 and all(r.levelno == logging.INFO for r in said)


def test_refused_servo_at_run_time_is_a_recorded_error_and_refreshing_stops():
    b = Bench(FakeBoardConfig(frame="servo"), mixing="host", method="servo")
    b.s.start(0.0)
    b.run(5.0, until=lambda: b.s.ready)
    b.board.cfg.frame = "skid"  # the outputs were given a motor function behind our back
    b.board.feed(b.s.set_pulses({1: 1700, 3: 1700}, b.now), b.now)
    b.run(0.3)
    assert isinstance(b.s.error, DeviceError) and "SERVOn_FUNCTION" in str(b.s.error)
    assert len(b.of(Failed)) == 1 and b.s.set_pulses({1: 1700, 3: 1700}, b.now) == b""
    n = len(b.board.commands)
    b.run(0.5)
    assert all(c != 183 for _, c, _, _ in list(b.board.commands)[n:])


def test_stop_returns_neutral_for_an_urgent_write_and_refreshes_it():
    b = Bench()
    b.s.start(0.0)
    b.run(5.0, until=lambda: b.s.ready)
    b.board.feed(b.s.set_pulses({3: 1800, 1: 1500}, b.now), b.now)
    t0 = b.now
    b.board.feed(b.s.stop(b.now), b.now)
    b.run(0.3)
    after = b.received("RC_CHANNELS_OVERRIDE", t0 + b.dt / 2)
    assert len(after) >= 2 and all(f["chan3_raw"] == 1500 for _, f in after)
    assert b.board.outputs[2] == 1500


def _heartbeats(events) -> int:
    return sum(1 for e in events if hasattr(e, "get_type") and e.get_type() == "HEARTBEAT")


@settings(max_examples=40, deadline=None)
@given(cuts=st.lists(st.integers(min_value=1, max_value=64), min_size=1, max_size=20),
       junk=st.binary(max_size=40))
def test_any_chunking_and_leading_garbage_give_the_same_messages(cuts, junk):
    b = Bench()
    b.s.start(0.0)
    b.run(3.0)
    stream = bytes(b.wire)
    whole = MavlinkPwmSession(b.config)
    want = _heartbeats(whole.feed(stream, 0.0))
    s = MavlinkPwmSession(b.config)
    data = junk.replace(b"\xfd", b"\x00").replace(b"\xfe", b"\x00") + stream
    events, i, k = [], 0, 0
    while i < len(data):
        n = cuts[k % len(cuts)]
        events += s.feed(data[i:i + n], 0.0)
        i, k = i + n, k + 1
    assert want >= 3 and _heartbeats(events) == want
