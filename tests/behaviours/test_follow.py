"""The follow state machine, fed scripted percepts and base states: every transition, with its guard."""

from __future__ import annotations

import dataclasses
import math

import pytest

from behaviours.follow import STATES, TRANSITIONS, FollowBehaviour
from behaviours.follow_config import FollowConfig, ObstacleConfig, SearchConfig
from core.types import BaseState, PanTiltLimits, PanTiltState, Pose2D, RangeReading
from vision.types import Percept, Rect, TargetEstimate

RATE = 20.0


def target(bearing_deg: float = 0.0, distance: float | None = 1.5, predicted: bool = False) -> TargetEstimate:
    return TargetEstimate(1, Rect(100, 100, 20, 20), (110.0, 110.0), 400.0, math.radians(bearing_deg), 0.0, distance,
                          predicted=predicted)


def percept(t: float, tgt: TargetEstimate | None) -> Percept:
    return Percept(t, targets=(tgt,) if tgt else (), followed_id=tgt.id if tgt else None)


def base(t: float, bump: bool = False, front_range: float | None = None, theta: float = 0.0) -> BaseState:
    ranges = (RangeReading(0.0, front_range),) if front_range is not None else ()
    return BaseState(t, Pose2D(0.0, 0.0, theta), bumpers=(bump,), ranges=ranges)


class Script:
    def __init__(self, cfg: FollowConfig | None = None, head_limits: PanTiltLimits | None = None) -> None:
        self.b = FollowBehaviour(cfg or FollowConfig(), RATE, head_limits)
        self.t = 0.0
        self.cmd = None

    def run(self, seconds: float, tgt=None, **base_kw):
        n = int(round(seconds * RATE))
        for _ in range(n):
            self.t += 1.0 / RATE
            tg = tgt(self.t) if callable(tgt) else tgt
            self.cmd = self.b.step(percept(self.t, tg), base(self.t, **base_kw), self.t)
        return self.cmd


def test_machine_is_declared_as_data() -> None:
    assert set(STATES) == {"search", "centre", "follow", "wait_on_obstacle", "reacquire"}
    for tr in TRANSITIONS:
        assert tr["dest"] in STATES and tr["trigger"]


def test_search_rotates_at_seed_rate() -> None:
    s = Script()
    cmd = s.run(1.0)
    assert s.b.state == "search"
    assert cmd.v == 0.0 and cmd.w == pytest.approx(0.62)


def test_search_circle_mode_drives_forward() -> None:
    s = Script(FollowConfig(search=SearchConfig(mode="circle")))
    cmd = s.run(3.0)
    assert cmd.v > 0.05 and cmd.w > 0.05


def test_found_then_centre_then_follow() -> None:
    s = Script()
    s.run(0.1, target(30))
    assert s.b.state == "centre"
    assert s.cmd.v == 0.0 and s.cmd.w > 0  # turning left toward +30 deg
    s.run(0.5, target(2))
    assert s.b.state == "follow"
    cmd = s.run(2.0, target(0, 1.6))
    assert cmd.v > 0.1  # too far: drive forward
    cmd = s.run(3.0, target(0, 0.7))
    assert cmd.v < 0  # too close: back up
    reasons = [c.reason for c in s.b.changes]
    assert any("target at" in r for r in reasons) and any("within tolerance" in r for r in reasons)


def test_follow_speed_is_capped() -> None:
    s = Script(FollowConfig(max_v=0.2))
    s.run(0.5, target(0))
    cmd = s.run(5.0, target(0, 4.0))
    assert cmd.v == pytest.approx(0.2, abs=1e-6)


def test_off_centre_goes_back_to_centring() -> None:
    s = Script()
    s.run(0.5, target(0))
    assert s.b.state == "follow"
    s.run(0.1, target(40))
    assert s.b.state == "centre"


def test_lost_target_reacquires_then_searches() -> None:
    s = Script(FollowConfig(reacquire_time=2.0))
    s.run(0.5, target(10))
    s.run(0.5, target(0))
    assert s.b.state == "follow"
    s.run(0.5, None)
    assert s.b.state == "reacquire"
    s.run(1.0, target(3))  # back within the reacquire time: straight to follow, no search
    assert s.b.state == "follow"
    assert "search" not in [c.dest for c in s.b.changes[1:]]
    s.run(0.5, None)
    s.run(2.5, None)
    assert s.b.state == "search"


def test_reacquire_turns_toward_predicted_bearing() -> None:
    s = Script()
    s.run(0.5, target(-6))
    s.run(0.5, None)
    assert s.b.state == "reacquire"
    assert s.cmd.w < 0 and s.cmd.v == 0.0


def test_bumper_stops_at_once_and_waits_for_clear() -> None:
    cfg = FollowConfig(obstacle=ObstacleConfig(clear_hold=1.0))
    s = Script(cfg)
    s.run(0.5, target(0))
    s.run(2.0, target(0, 2.0))
    assert s.cmd.v > 0.1
    cmd = s.run(0.05, target(0, 2.0), bump=True)  # one tick
    assert s.b.state == "wait_on_obstacle" and cmd.v == 0.0 and cmd.w == 0.0
    s.run(0.5, target(0, 2.0))
    assert s.b.state == "wait_on_obstacle"  # not clear for long enough yet
    s.run(0.6, target(0, 2.0))
    assert s.b.state in ("centre", "follow")


def test_range_ahead_stops_only_when_moving_toward_it() -> None:
    s = Script()
    s.run(0.5, target(0))
    s.run(1.0, target(0, 2.0))
    cmd = s.run(0.05, target(0, 2.0), front_range=0.3)
    assert s.b.state == "wait_on_obstacle" and cmd.v == 0.0
    s2 = Script()
    s2.run(1.0, None, front_range=0.3)  # rotating in place with a wall ahead is fine
    assert s2.b.state == "search"


def test_back_off_after_bump() -> None:
    cfg = FollowConfig(obstacle=ObstacleConfig(back_off=0.1))
    s = Script(cfg)
    s.run(0.5, target(0))
    s.run(1.0, target(0, 2.0))
    cmd = s.run(0.1, target(0, 2.0), bump=True)
    assert s.b.state == "wait_on_obstacle"
    cmd = s.run(0.2, target(0, 2.0))
    assert cmd.v < 0


def test_speech_on_state_change() -> None:
    s = Script(FollowConfig(speech={"centre": "I see you", "reacquire": "Where did you go?"}))
    says = []
    for _ in range(5):
        s.run(0.05, target(20))
        says.append(s.cmd.say)
    assert says.count("I see you") == 1


def test_ptz_head_tracks_and_body_follows_the_head() -> None:
    lim = PanTiltLimits(-1.7, 1.7, -0.4, 0.4, 1.4, 1.2)
    b = FollowBehaviour(FollowConfig(), RATE, lim)
    head = PanTiltState(0.0, pan=0.0, tilt=0.0)
    t = 0.0
    for _ in range(40):
        t += 1 / RATE
        tgt = target(20.0)  # target fixed 20 deg left of the body
        in_image = tgt.bearing  # body-relative bearing; the camera sees it at bearing - pan
        seen = dataclasses.replace(percept(t, tgt), pan=head.pan)  # the frame was taken at this pan
        cmd = b.step(seen, base(t), t, head)
        head = PanTiltState(t, pan=cmd.pan if cmd.pan is not None else head.pan, tilt=0.0)
    assert head.pan == pytest.approx(math.radians(20.0), abs=math.radians(3))
    assert cmd.w > 0  # body turns to bring the head back to centre
    assert in_image


def test_sweep_search_moves_head_then_body() -> None:
    lim = PanTiltLimits(-1.7, 1.7, -0.4, 0.4, 1.4, 1.2)
    cfg = FollowConfig(search=SearchConfig(mode="sweep", sweep_range_deg=40, sweep_rate_deg=80))
    b = FollowBehaviour(cfg, RATE, lim)
    head = PanTiltState(0.0)
    t, pans, ws = 0.0, [], []
    for _ in range(int(6 * RATE)):
        t += 1 / RATE
        cmd = b.step(percept(t, None), base(t), t, head)
        head = PanTiltState(t, pan=cmd.pan if cmd.pan is not None else head.pan)
        pans.append(head.pan)
        ws.append(cmd.w)
    assert max(pans) == pytest.approx(math.radians(40)) and min(pans) == pytest.approx(-math.radians(40))
    assert ws[0] == 0.0 and max(ws) > 0.3  # the body turned only after an empty sweep


def test_back_off_stops_for_something_behind() -> None:
    cfg = FollowConfig(obstacle=ObstacleConfig(back_off=0.3))
    b = FollowBehaviour(cfg, RATE)
    t = 0.0
    for _ in range(10):
        t += 1 / RATE
        b.step(percept(t, target(0)), base(t), t)
    for _ in range(40):
        t += 1 / RATE
        b.step(percept(t, target(0, 2.0)), base(t), t)
    t += 1 / RATE
    b.step(percept(t, target(0, 2.0)), base(t, bump=True), t)
    behind = BaseState(t, Pose2D(), ranges=(RangeReading(math.pi, 0.2),))
    cmds = []
    for _ in range(5):
        t += 1 / RATE
        cmds.append(b.step(percept(t, target(0, 2.0)), behind, t))
    assert b.state == "wait_on_obstacle"
    assert all(c.v == 0.0 for c in cmds[1:])  # a wall 0.2 m behind: no backing into it


def test_head_commands_stay_inside_the_head_limits() -> None:
    lim = PanTiltLimits(-0.5, 0.5, -0.2, 0.2, 1.4, 1.2)
    b = FollowBehaviour(FollowConfig(), RATE, lim)
    head = PanTiltState(0.0, pan=0.49, tilt=-0.19)
    t = 0.0
    for _ in range(20):
        t += 1 / RATE
        tgt = TargetEstimate(1, Rect(0, 0, 5, 5), (2.0, 2.0), 25.0, 1.2, -0.6, 1.5)
        cmd = b.step(percept(t, tgt), base(t), t, head)
        assert cmd.pan is None or -0.5 <= cmd.pan <= 0.5
        assert cmd.tilt is None or -0.2 <= cmd.tilt <= 0.2


def test_reacquire_looks_where_the_tracker_predicts() -> None:
    s = Script()
    s.run(0.5, target(0))
    s.run(0.5, None)
    assert s.b.state == "reacquire"
    # the tracker still predicts the target, now 15 deg to the right: turn that way
    cmd = s.run(0.5, target(-15, predicted=True))
    assert s.b.state == "reacquire" and cmd.w < -0.1
