"""Backing off along the body's own recent path on a base that cannot see behind it; a range that jumps
further than the target could move; and a wait on a range ahead that turns to look for a target out of
sight. Pure logic: percepts and base states in, commands out."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from behaviours.follow import FollowBehaviour
from behaviours.follow_config import FollowConfig, ObstacleConfig
from behaviours.retrace import BodyTrail
from behaviours.target_track import TargetTrack
from core.types import BaseState, DriveLimits, Pose2D, RangeReading
from vision.types import Percept, Rect, TargetEstimate

RATE = 20.0
KOBUKI = DriveLimits(max_v=0.7, max_w=3.14, max_accel=0.5)  # no ranger at all, as configs/kobuki.yaml


def seen_at(tx: float, ty: float, pose: Pose2D, distance: float | None = None) -> TargetEstimate:
    """The target at world (tx, ty) as seen from a body at `pose`; `distance` overrides the true range."""
    dx, dy = tx - pose.x, ty - pose.y
    bearing = math.atan2(dy, dx) - pose.theta
    return TargetEstimate(1, Rect(100, 100, 20, 20), (110.0, 110.0), 400.0, bearing, 0.0,
                          math.hypot(dx, dy) if distance is None else distance, label="ball")


class World:
    """A body that goes where its commands take it (unicycle, perfect odometry) and a scripted target."""

    def __init__(self, cfg: FollowConfig, limits: DriveLimits | None = KOBUKI, ranges=()) -> None:
        self.b = FollowBehaviour(cfg, RATE, None, limits)
        self.pose = Pose2D(0.0, 0.0, 0.0)
        self.t = 0.0
        self.cmd = None
        self.ranges = ranges

    def go(self, seconds: float, where, distance=None, ranges=None):
        for _ in range(int(round(seconds * RATE))):
            self.t += 1.0 / RATE
            pos = where(self.t) if callable(where) else where
            tg = seen_at(pos[0], pos[1], self.pose, distance) if pos is not None else None
            p = Percept(self.t, targets=(tg,) if tg else (), followed_id=tg.id if tg else None)
            st_ = BaseState(self.t, self.pose, ranges=self.ranges if ranges is None else ranges)
            self.cmd = self.b.step(p, st_, self.t)
            dt = 1.0 / RATE
            th = self.pose.theta + self.cmd.w * dt
            self.pose = Pose2D(self.pose.x + self.cmd.v * dt * math.cos(th),
                               self.pose.y + self.cmd.v * dt * math.sin(th), th)
        return self.cmd


def walk(x0: float, speed: float, t0: float):
    """A target on the x axis moving at `speed` (negative: toward -x) from x0 at time t0."""
    return lambda t: (x0 + speed * max(0.0, t - t0), 0.0)


# ---- the trail itself ---------------------------------------------------------------------------------

def drive_straight(trail: BodyTrail, length: float, t0: float = 0.0, speed: float = 0.5) -> float:
    t, x = t0, 0.0
    while x < length:
        trail.add(t, x, 0.0)
        t += 1.0 / RATE
        x = min(length, x + speed / RATE)
    trail.add(t, x, 0.0)
    return t


def test_a_body_that_drove_straight_can_back_up_along_its_path() -> None:
    trail = BodyTrail(window=10.0)
    drive_straight(trail, 1.0)
    assert trail.room_behind(1.0, 0.0, 0.0, limit=0.8) == pytest.approx(0.8 - trail.width, abs=0.03)


def test_no_room_behind_a_body_that_never_moved_or_has_turned_round() -> None:
    still = BodyTrail()
    for k in range(40):
        still.add(k / RATE, 0.0, 0.0)
    assert still.room_behind(0.0, 0.0, 0.0) == 0.0
    trail = BodyTrail()
    drive_straight(trail, 1.0)
    assert trail.room_behind(1.0, 0.0, math.pi) == 0.0  # facing back the way it came: behind is unknown
    assert trail.room_behind(1.0, 0.0, math.pi / 2) == 0.0  # turned sideways


def test_the_path_is_forgotten_after_the_window() -> None:
    trail = BodyTrail(window=2.0)
    t = drive_straight(trail, 1.0)
    for k in range(int(3 * RATE)):  # standing 3 s at the end
        trail.add(t + k / RATE, 1.0, 0.0)
    assert trail.room_behind(1.0, 0.0, 0.0) == 0.0


def test_a_jump_in_odometry_is_not_ground_covered() -> None:
    trail = BodyTrail()
    trail.add(0.0, 0.0, 0.0)
    trail.add(0.05, 1.0, 0.0)  # 1 m in one tick: a reset, not a drive
    assert trail.room_behind(1.0, 0.0, 0.0) == 0.0


@settings(max_examples=60, deadline=None)
@given(length=st.floats(0.0, 2.0), theta=st.floats(-math.pi, math.pi), limit=st.floats(0.05, 1.5))
def test_room_behind_never_reaches_past_where_the_body_has_been(length: float, theta: float, limit: float) -> None:
    trail = BodyTrail()
    drive_straight(trail, length)
    room = trail.room_behind(length, 0.0, theta, limit=limit)
    assert 0.0 <= room <= min(limit, length) + 1e-9
    if abs(theta) > 0.3:  # facing well off the path: backing up leaves it at once
        assert room <= 0.2


# ---- backing off on a base with no ranger behind -------------------------------------------------------

def test_a_blind_base_backs_off_fast_along_the_path_it_just_drove() -> None:
    """Kobuki-like: chasing a target forward, then it turns back at the robot: the body backs up along its
    own path faster than max_reverse; without that path (retrace_time 0) at max_reverse only."""
    backs = []
    for retrace in (10.0, 0.0):
        w = World(FollowConfig(max_v=0.35, chase_reverse=0.5, obstacle=ObstacleConfig(retrace_time=retrace)))
        w.go(0.5, (1.0, 0.0))
        w.go(4.0, walk(1.0, 0.4, w.t))  # pulls away: the body follows it 1.5 m or so forward
        assert w.pose.x > 1.0
        turn = w.t
        x_turn = 1.0 + 0.4 * 4.0
        w.go(1.5, lambda t: (x_turn - 0.45 * (t - turn), 0.0))  # and comes back at the robot
        backs.append(min(w.cmd.v, 0.0))
    assert backs[0] < -0.3  # retracing: up to chase_reverse
    assert backs[1] == pytest.approx(-0.1, abs=1e-3)  # blind, no retracing: max_reverse


def test_retracing_brakes_before_the_path_ends() -> None:
    """Backing up along a short path: the speed falls with the room left, and the body does not back
    further than the path (plus what braking from max_reverse takes)."""
    w = World(FollowConfig(max_v=0.35, chase_reverse=0.5))
    w.go(0.5, (1.0, 0.0))
    w.go(2.0, walk(1.0, 0.3, w.t))
    start_x = 0.0
    turn = w.t
    x_turn = 1.0 + 0.3 * 2.0
    cmds = []
    for _ in range(int(6 * RATE)):
        w.go(1.0 / RATE, lambda t: (x_turn - 0.5 * (t - turn), 0.0))
        cmds.append((w.pose.x, w.cmd.v))
    assert min(v for _, v in cmds) < -0.2  # it did back off fast
    # past the start of its path it is back to max_reverse (the target is still coming)
    assert all(v >= -0.1 - 1e-3 for x, v in cmds if x < start_x - 0.05)


# ---- a range that jumps ---------------------------------------------------------------------------------

def test_the_track_turns_down_a_range_the_target_could_not_have_reached() -> None:
    tr = TargetTrack(max_speed=0.9)
    for k in range(10):
        assert tr.observe(k * 0.05, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert not tr.observe(0.5, 0.0, 0.0, 0.0, 0.0, 6.0)  # 5 m in 50 ms: a frame-cut box, not the target
    assert math.hypot(tr.x, tr.y) == pytest.approx(1.0, abs=0.05)
    for k in range(12):  # but a range that stays there for max_gap: the track was wrong, it restarts
        tr.observe(0.55 + k * 0.05, 0.0, 0.0, 0.0, 0.0, 6.0)
    assert math.hypot(tr.x, tr.y) == pytest.approx(6.0, abs=0.05)


def test_a_range_spike_does_not_make_the_follower_chase() -> None:
    w = World(FollowConfig(max_v=0.35, chase_reverse=0.5))
    w.go(1.5, (1.0, 0.0))
    assert w.b.state == "follow"
    cmd = w.go(0.3, (1.0, 0.0), distance=8.0)  # half hidden: ranged 8 m for a moment
    assert cmd.v < 0.1  # the track's range, about 1 m: no chase at 8 m's error


# ---- waiting on a range ahead ---------------------------------------------------------------------------

def _stopped_by_a_range() -> World:
    w = World(FollowConfig(max_v=0.35), ranges=())
    w.go(1.0, (2.0, 0.0))
    assert w.b.state == "follow" and w.cmd.v > 0
    wall = (RangeReading(0.0, 0.3),)
    w.go(0.05, (2.0, 0.0), ranges=wall)
    assert w.b.state == "wait_on_obstacle" and w.cmd.v == 0.0 and w.cmd.w == 0.0  # the stop itself
    return w


def test_a_wait_on_a_range_turns_in_place_to_look_for_a_target_out_of_sight() -> None:
    w = _stopped_by_a_range()
    cmd = w.go(1.0, None, ranges=(RangeReading(0.0, 0.3),))
    assert w.b.state == "wait_on_obstacle"
    assert cmd.v == 0.0 and abs(cmd.w) > 0.3 and "turning" in cmd.reason


def test_a_wait_with_the_target_in_view_holds_still() -> None:
    w = _stopped_by_a_range()
    cmd = w.go(1.0, (2.0, 0.0), ranges=(RangeReading(0.0, 0.3),))
    assert w.b.state == "wait_on_obstacle" and cmd.v == 0.0 and cmd.w == 0.0


def test_a_wait_on_contact_never_turns() -> None:
    w = World(FollowConfig(max_v=0.35))
    w.go(1.0, (2.0, 0.0))
    for _ in range(20):
        w.t += 1.0 / RATE
        cmd = w.b.step(Percept(w.t), BaseState(w.t, w.pose, bumpers=(True,)), w.t)
        assert cmd.w == 0.0 and cmd.v <= 0.0
    assert w.b.state == "wait_on_obstacle"
