"""The follower that keeps up and re-acquires by prediction: chase speed, the predicted track, the search side,
and re-acquiring only a candidate that matches the target. Pure logic: percepts in, commands out."""

from __future__ import annotations

import math

import pytest

from behaviours.follow import FollowBehaviour
from behaviours.follow_config import FollowConfig, SearchConfig
from core.types import BaseState, DriveLimits, PanTiltLimits, PanTiltState, Pose2D, RangeReading
from vision.types import Percept, Rect, TargetEstimate

RATE = 20.0
BASE = DriveLimits(max_v=0.6, max_w=2.0, max_accel=0.8)


def seen(x: float, y: float, conf: float = 1.0, label: str = "ball", tid: int = 1) -> TargetEstimate:
    """The target at (x, y) in the frame of a body standing at the origin facing +x."""
    return TargetEstimate(tid, Rect(100, 100, 20, 20), (110.0, 110.0), 400.0, math.atan2(y, x), 0.0,
                          math.hypot(x, y), confidence=conf, label=label)


def state(t: float, front: float | None = None, rear: bool = True) -> BaseState:
    """The base's state; `rear`: a rear ranger that sees nothing (the rear is known clear)."""
    ranges = ((RangeReading(0.0, front),) if front is not None else ()) + ((RangeReading(math.pi, None),) if rear else ())
    return BaseState(t, Pose2D(0.0, 0.0, 0.0), ranges=ranges)


class Run:
    def __init__(self, cfg: FollowConfig | None = None, limits: DriveLimits | None = BASE,
                 head: PanTiltLimits | None = None, rear: bool = True) -> None:
        self.b = FollowBehaviour(cfg or FollowConfig(max_v=0.3), RATE, head, limits)
        self.rear = rear
        self.t = 0.0
        self.cmd = None
        self.head = PanTiltState(0.0, 0.0) if head is not None else None

    def go(self, seconds: float, where=None, front: float | None = None):
        for _ in range(int(round(seconds * RATE))):
            self.t += 1.0 / RATE
            tg = where(self.t) if callable(where) else where
            p = Percept(self.t, targets=(tg,) if tg else (), followed_id=tg.id if tg else None)
            self.cmd = self.b.step(p, state(self.t, front, self.rear), self.t, self.head)
        return self.cmd


def pulling_away(t0: float, speed: float = 0.55):
    """From time t0, walking straight away from a body that (in these scripts) does not move."""
    return lambda t: seen(1.0 + speed * (t - t0), 0.0)


def test_speed_rises_to_the_base_limit_when_the_target_pulls_away() -> None:
    r = Run()
    r.go(0.5, seen(1.0, 0.0))
    assert r.b.state == "follow"
    cmd = r.go(3.0, pulling_away(r.t))  # 2.6 m and going
    assert cmd.v == pytest.approx(0.6, abs=1e-3)  # the base's own 0.6 m/s, not max_v's 0.3


def test_without_the_base_limits_max_v_still_caps() -> None:
    r = Run(limits=None)
    r.go(0.5, seen(1.0, 0.0))
    assert r.go(3.0, pulling_away(r.t)).v == pytest.approx(0.3, abs=1e-6)


def test_chase_v_caps_the_chase_below_the_base() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_v=0.45))
    r.go(0.5, seen(1.0, 0.0))
    assert r.go(3.0, pulling_away(r.t)).v == pytest.approx(0.45, abs=1e-3)


def test_a_far_target_standing_still_is_approached_at_the_cruise_speed() -> None:
    r = Run()
    r.go(0.5, seen(1.0, 0.0))
    assert r.go(3.0, seen(3.0, 0.0)).v == pytest.approx(0.3, abs=1e-6)


def test_near_the_set_distance_the_cruise_speed_still_caps() -> None:
    r = Run()
    r.go(0.5, seen(1.0, 0.0))
    cmd = r.go(4.0, seen(1.1, 0.0))  # 0.1 m long and standing still: no chase
    assert 0.0 < cmd.v <= 0.3 * 1.1


def test_chase_slows_for_an_obstacle_ahead_so_it_can_still_stop() -> None:
    r = Run()
    r.go(0.5, seen(1.0, 0.0))
    cmd = r.go(3.0, pulling_away(r.t), front=0.55)  # 0.05 m of room beyond stop + margin: brakes from 0.28 m/s
    assert cmd.v <= 0.3 + 1e-6


def moving_left(t: float, speed: float = 0.5):
    """A target 2 m ahead walking to the robot's left (+y)."""
    return seen(2.0, -0.5 + speed * t)


def test_lost_while_moving_turns_and_drives_toward_the_prediction() -> None:
    r = Run()
    r.go(2.0, moving_left)  # seen up to y = 0.5 m
    assert r.b.state in ("centre", "follow")
    last_bearing = math.atan2(0.5, 2.0)
    r.go(1.0, None)  # hidden: by now it should be near y = 1.0 m
    assert r.b.state == "reacquire"
    assert r.cmd.w > 0.3  # turning left, toward where it went
    assert r.cmd.v > 0.05  # and driving: it is 2.2 m away, beyond the 1 m set distance
    assert "predicted track" in r.cmd.reason
    assert "+" in r.cmd.reason and float(r.cmd.reason.split("(")[1].split(" deg")[0]) > math.degrees(last_bearing) + 5


def test_lost_while_moving_points_the_head_at_the_prediction() -> None:
    head = PanTiltLimits(-1.5, 1.5, -0.5, 0.5, 1.5, 1.0)
    r = Run(head=head)
    r.go(2.0, moving_left)
    r.go(1.0, None)
    assert r.b.state == "reacquire"
    assert r.cmd.pan is not None and r.cmd.pan > math.atan2(0.5, 2.0) + 0.05  # beyond where it vanished
    assert r.cmd.w > 0.3  # the body turns too


def test_prediction_is_bounded_in_time() -> None:
    r = Run(FollowConfig(max_v=0.3, predict_time=1.0, reacquire_time=3.0))
    r.go(2.0, moving_left)
    r.go(2.5, None)
    assert r.b.state == "reacquire" and "predicted track" not in r.cmd.reason
    assert r.cmd.v == 0.0  # stopped driving after the 1 s horizon (and the ramp down)
    assert r.cmd.w > 0.1  # still turned toward where the track ended, left of where it vanished


def test_a_still_target_is_looked_for_where_it_was() -> None:
    r = Run()
    r.go(2.0, seen(2.0, 0.3))
    r.go(0.5, None)
    assert r.b.state == "reacquire" and r.cmd.v == 0.0 and "predicted track" not in r.cmd.reason


def test_search_starts_on_the_side_the_target_was_moving_toward() -> None:
    # last seen a little to the left (+), but walking to the right: search turns right first
    r = Run(FollowConfig(max_v=0.3, reacquire_time=1.0, predict_time=0.5))
    r.go(1.5, lambda t: seen(2.0, 0.8 - 0.5 * t))
    assert r.b.state in ("centre", "follow")
    r.go(2.5, None)
    assert r.b.state == "search"
    assert r.cmd.w < 0


def test_sweep_search_starts_its_head_toward_that_side() -> None:
    head = PanTiltLimits(-1.5, 1.5, -0.5, 0.5, 1.5, 1.0)
    r = Run(FollowConfig(max_v=0.3, reacquire_time=1.0, predict_time=0.5, search=SearchConfig(mode="sweep")), head=head)
    r.go(1.5, lambda t: seen(2.0, 0.8 - 0.5 * t))
    for _ in range(100):
        first = r.go(0.05, None).pan
        if r.b.state == "search":
            break
    assert r.b.state == "search"
    second = r.go(0.05, None).pan
    assert second < first < 0.0  # sweeping right first


def test_search_takes_no_low_confidence_candidate() -> None:
    r = Run()
    r.go(1.0, seen(2.0, 0.0, conf=0.1))
    assert r.b.state == "search"
    r.go(0.2, seen(2.0, 0.0, conf=0.9))
    assert r.b.state in ("centre", "follow")


def test_reacquire_takes_only_the_same_class() -> None:
    r = Run()
    r.go(1.0, seen(1.2, 0.0, label="ball"))
    r.go(0.5, None)
    assert r.b.state == "reacquire"
    r.go(0.3, seen(1.2, 0.1, label="shirt", tid=2))
    assert r.b.state == "reacquire"
    r.go(0.1, seen(1.2, 0.1, label="ball", tid=3))
    assert r.b.state in ("centre", "follow")


def test_reacquire_ignores_a_twin_far_from_the_prediction() -> None:
    r = Run()
    r.go(2.0, seen(1.5, 0.0))  # a still target, straight ahead
    r.go(0.5, None)
    assert r.b.state == "reacquire"
    r.go(0.5, seen(1.0, 2.5, tid=2))  # same colour, 2.7 m from where the target was
    assert r.b.state == "reacquire"
    r.go(0.1, seen(1.5, 0.1, tid=3))
    assert r.b.state in ("centre", "follow")


def test_a_target_passing_close_by_is_turned_after_faster_than_the_bearing_alone_would() -> None:
    # hidden as it crosses 1 m ahead at 0.5 m/s: the prediction sweeps round at about 0.5 rad/s
    def close(t: float) -> TargetEstimate:
        return seen(1.0, -0.5 + 0.5 * t)

    turns = []
    for ff in (1.0, 0.0):
        r = Run(FollowConfig(max_v=0.3, feedforward=ff))
        r.go(1.0, close)
        r.go(0.35, None)
        assert r.b.state == "reacquire" and "predicted track" in r.cmd.reason
        turns.append(r.cmd.w)
    assert turns[0] > turns[1] + 0.2


def coming_at(t0: float, speed: float = 0.5, start: float = 1.0):
    """From time t0, walking straight at a body that (in these scripts) does not move."""
    return lambda t: seen(max(0.3, start - speed * (t - t0)), 0.0)


def test_backing_off_speeds_up_to_chase_reverse_when_the_target_comes_at_the_robot() -> None:
    backs = []
    for rev in (None, 0.5):
        r = Run(FollowConfig(max_v=0.3, chase_reverse=rev))
        r.go(0.5, seen(1.0, 0.0))
        backs.append(r.go(0.8, coming_at(r.t)).v)  # 0.6 m and closing at 0.5 m/s
    assert backs[0] == pytest.approx(-0.1, abs=1e-3)  # max_reverse alone: 0.1 m/s
    assert backs[1] < -0.3  # chase_reverse: backing off nearly as fast as it comes


def test_a_base_that_cannot_see_behind_never_backs_up_faster_than_max_reverse() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5), rear=False)
    r.go(0.5, seen(1.0, 0.0))
    assert r.go(0.8, coming_at(r.t)).v == pytest.approx(-0.1, abs=1e-3)  # blind: max_reverse, not 0.5 m/s


def test_a_target_standing_too_close_is_backed_off_at_max_reverse_only() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5))
    r.go(0.5, seen(1.0, 0.0))
    assert r.go(3.0, seen(0.5, 0.0)).v == pytest.approx(-0.1, abs=1e-3)


def test_chase_reverse_brakes_for_a_range_behind() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5))
    r.go(0.5, seen(1.0, 0.0))
    for _ in range(16):
        r.t += 1.0 / RATE
        tg = coming_at(0.5)(r.t)
        st = BaseState(r.t, Pose2D(0.0, 0.0, 0.0), ranges=(RangeReading(math.pi, 0.5),))
        r.cmd = r.b.step(Percept(r.t, targets=(tg,), followed_id=tg.id), st, r.t)
    assert -0.1 - 1e-3 <= r.cmd.v < 0.0  # no room behind beyond stop + margin: no faster than max_reverse


def test_centring_a_moving_target_keeps_its_distance() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5))
    # seen 30 deg off to the left, walking at the robot: centring must not stand still meanwhile
    cmd = r.go(0.6, lambda t: seen(1.0 - 0.5 * t, 0.577 * (1.0 - 0.5 * t)))
    assert r.b.state == "centre"
    assert cmd.v < -0.05 and cmd.w > 0


def test_centring_a_still_target_turns_in_place() -> None:
    r = Run()
    cmd = r.go(0.3, seen(1.5, 0.9))
    assert r.b.state == "centre" and cmd.v == 0.0 and cmd.w > 0


def test_a_receding_rate_does_not_push_the_robot_on_inside_the_set_distance() -> None:
    # walking away, then turning back: the receding-rate estimate lags, the command must not
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5, max_accel=10.0, max_jerk=100.0))  # the controller, unramped
    r.go(0.5, seen(1.0, 0.0))
    r.go(1.0, pulling_away(r.t))
    t1 = r.t
    cmd = r.go(0.45, lambda t: seen(1.5 - 1.5 * (t - t1), 0.0))  # back to 0.83 m within 0.45 s
    assert cmd.v < 0.15


def test_a_moving_target_lost_close_by_is_looked_for_backing_off_and_turning_hard() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5))
    r.go(1.0, lambda t: seen(0.8 - 0.4 * t, -0.2 - 0.2 * t))  # coming in on the right to 0.57 m, passing close by
    r.go(0.5, None)
    assert r.b.state == "reacquire"
    assert "lost close by" in r.cmd.reason
    assert r.cmd.v < 0.0 and r.cmd.w < -0.5  # backing off, turning right hard


def test_search_turns_toward_a_candidate_the_tracker_does_not_trust_yet() -> None:
    r = Run()
    r.go(0.5)
    assert r.cmd.w > 0  # searching left
    cand = TargetEstimate(1, Rect(100, 100, 20, 20), (110.0, 110.0), 400.0, math.radians(-25), 0.0, 1.8,
                          predicted=True)
    cmd = r.go(0.5, cand)  # (the turn ramps at the angular acceleration limit)
    assert r.b.state == "search" and cmd.w < 0 and "toward a candidate" in cmd.reason


def test_a_prediction_never_moves_faster_than_the_track_allows() -> None:
    from behaviours.target_track import TargetTrack

    tr = TargetTrack(max_speed=0.9)
    for k in range(10):  # a range jumping 0.5 m a frame: 10 m/s
        tr.observe(0.1 * k, 0.0, 0.0, 0.0, 0.0, 1.0 + 0.5 * k)
    p = tr.predict(1.9, 1.0)
    assert p.speed == pytest.approx(0.9)
    assert p.x == pytest.approx(tr.x + 0.9, abs=1e-6)
