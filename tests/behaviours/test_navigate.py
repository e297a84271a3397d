"""The navigate behaviour's potential field: toward the goal, away from echoes, stop when blocked."""

from __future__ import annotations

import math

from behaviours.navigate import Navigate
from core.types import BaseState, Pose2D, RangeReading


def state(theta=0.0, ranges=()):
    return BaseState(0.0, Pose2D(0.0, 0.0, theta), ranges=tuple(RangeReading(a, d) for a, d in ranges))


def test_no_goal_no_motion():
    cmd = Navigate(lambda now: None).step(None, state(), 0.0)
    assert (cmd.v, cmd.w) == (0.0, 0.0)


def test_goal_ahead_drives_straight_and_a_goal_to_the_left_turns_left():
    ahead = Navigate(lambda now: 0.0).step(None, state(), 0.0)
    assert ahead.v > 0.4 and abs(ahead.w) < 1e-9
    left = Navigate(lambda now: 1.0).step(None, state(), 0.0)
    assert left.w > 0 and left.v < ahead.v


def test_an_echo_on_the_left_pushes_the_robot_right():
    cmd = Navigate(lambda now: 0.0).step(None, state(ranges=[(0.5, 0.8)]), 0.0)
    assert cmd.w < 0 and cmd.v > 0


def test_something_close_ahead_stops_the_robot():
    cmd = Navigate(lambda now: 0.0).step(None, state(ranges=[(0.0, 0.2)]), 0.0)
    assert cmd.v == 0.0


def test_turning_away_from_a_wall_keeps_one_direction():
    nav = Navigate(lambda now: math.pi / 2)  # goal straight into the wall on the left
    w1 = nav.step(None, state(ranges=[(1.57, 0.35), (0.0, 2.0)]), 0.0).w
    w2 = nav.step(None, state(theta=-0.05, ranges=[(1.57, 0.35), (0.0, 2.0)]), 0.1).w
    assert math.copysign(1, w1) == math.copysign(1, w2)
